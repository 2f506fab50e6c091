"""One exception root for gsr-sym; the CLI maps each to an exit code.

Every error names what is at fault (a field, a node id, an edge, a line), so a
user can fix the input without reading a traceback.
"""

from __future__ import annotations


class GsrError(Exception):
    """Root of every error gsr-sym raises on purpose."""

    #: CLI exit code for this error kind (bad input is 2 everywhere).
    exit_code: int = 2

    def __init__(self, message: str, *, where: str | None = None) -> None:
        self.message = message
        self.where = where
        super().__init__(f"{where}: {message}" if where else message)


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
