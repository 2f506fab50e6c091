"""One exception root for gsr-sym; the CLI maps each to an exit code.

Every error names what is at fault (a field, a node id, an edge, a line), so a
user can fix the input without reading a traceback.
"""

from __future__ import annotations

#: How much of an input an error message echoes (characters).
ECHO_LIMIT = 200


def a_noun(noun: str) -> str:
    """``a cube``, ``an item``: the article a message puts before a type or category name."""
    return f"{'an' if noun[:1].lower() in 'aeiou' else 'a'} {noun}"


def shown(text: str, limit: int = ECHO_LIMIT) -> str:
    """``text`` made safe to echo: control, format and surrogate characters escaped
    (an id holding ``ESC[2J`` cannot clear the terminal), cut to ``limit`` characters.

    >>> shown("red\x1b[2Jbox")
    'red\\x1b[2Jbox'
    """
    if len(text) > limit:
        cut = len(text)
        text = text[:limit]
    else:
        cut = 0
    if not text.isprintable():
        text = "".join(c if c.isprintable() or c == " " else _escape(c) for c in text)
    return f"{text}… ({cut} characters)" if cut else text


def _escape(c: str) -> str:
    o = ord(c)
    return f"\\x{o:02x}" if o < 0x100 else f"\\u{o:04x}" if o < 0x10000 else f"\\U{o:08x}"



class GsrError(Exception):
    """Root of every error gsr-sym raises on purpose."""

    #: CLI exit code for this error kind (bad input is 2 everywhere).
    exit_code: int = 2

    def __init__(self, message: str, *, where: str | None = None) -> None:
        self.message = message
        self.where = where
        super().__init__(f"{where}: {message}" if where else message)


class InputError(GsrError):
    """A file or stream could not be read as the input it should be (names the file)."""


class SceneGraphError(GsrError):
    """A scene graph is malformed or inconsistent (names the node or edge)."""


class TaxonomyError(GsrError):
    """A category is unknown or the taxonomy file is malformed."""


class PDDLError(GsrError):
    """A PDDL domain, problem or formula could not be read (names the line)."""


class CompileError(GsrError):
    """A scene graph cannot be compiled to the domain (names the object)."""


class GoalError(GsrError):
    """A goal formula is malformed or refers to unknown objects or predicates."""


class PlanFormatError(GsrError):
    """A plan file is malformed (names the field)."""


class LMError(GsrError):
    """A language-model policy or its prompt cannot be built or cannot act (names the spec or the file)."""
