"""File I/O for untrusted input: one bounded reader for every file gsr-sym opens, strict JSON,
and atomic writes so that nothing half-written ever appears.

The reader accepts regular files only (a FIFO, a device such as ``/dev/zero``, a
socket or a directory is refused before anything is read), reads at most
``cap + 1`` bytes, and turns every failure into the caller's
:class:`~gsr_sym.errors.GsrError` subclass naming the file.  The cap defaults to
64 MB; ``GSR_SYM_MAX_BYTES`` or an explicit ``cap`` raises it.

Strict JSON (:func:`loads_json`) refuses what :func:`json.loads` resolves
silently or crashes on: a duplicate key (named with its path, e.g.
``nodes[3].id``), an integer of more than :data:`MAX_INT_DIGITS` digits, a number
that overflows to infinity, and the non-JSON constants ``NaN``/``Infinity``.
"""

from __future__ import annotations

import contextlib
import gc
import json
import math
import os
import stat
import tempfile
from pathlib import Path
from typing import Any

from gsr_sym.errors import GsrError, shown

#: The default size cap of a file read (bytes); ``GSR_SYM_MAX_BYTES`` overrides it.
DEFAULT_MAX_BYTES = 64 * 1024 * 1024
#: Longest integer literal accepted in JSON input (an int64 has 19 digits).
MAX_INT_DIGITS = 20
_CHUNK = 1 << 20


def max_bytes() -> int:
    """The size cap in force: ``GSR_SYM_MAX_BYTES`` when set to a positive integer, else 64 MB."""
    env = os.environ.get("GSR_SYM_MAX_BYTES", "").strip()
    if env.isascii() and env.isdigit() and len(env) <= 18 and int(env) > 0:  # "²" or 5,000 digits: the default
        return int(env)
    return DEFAULT_MAX_BYTES


def _megabytes(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 100_000 else f"{n} bytes"


def _open_regular(path: str | Path, error: type[GsrError]) -> tuple[int, os.stat_result, str]:
    """A descriptor of a regular file (FIFOs, devices, sockets and directories refused unread)."""
    where = shown(os.fspath(path) if isinstance(path, (str, Path)) else repr(path))
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except (ValueError, UnicodeEncodeError):
        raise error("not a usable file name (it holds a NUL byte or an undecodable character)",
                    where=where) from None
    except OSError as exc:
        raise error(f"cannot read: {exc.strerror or exc}", where=where) from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise error("is a directory; give a file", where=where)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a device" if stat.S_ISCHR(st.st_mode)
                    or stat.S_ISBLK(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a file")
            raise error(f"is {kind}, not a regular file; give a file", where=where)
    except BaseException:
        os.close(fd)
        raise
    return fd, st, where


def open_regular(path: str | Path, *, error: type[GsrError] = GsrError):
    """A binary stream over a regular file (for reading line by line; see :func:`read_bytes`)."""
    fd, _, _ = _open_regular(path, error)
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def read_bytes(path: str | Path, *, cap: int | None = None, error: type[GsrError] = GsrError) -> bytes:
    """The bytes of a regular file, at most ``cap`` of them.

    Raises:
        error: the path is not a valid name, the file is missing, unreadable, not a
            regular file, or larger than ``cap``; the message names the file.
    """
    limit = max_bytes() if cap is None else cap
    fd, st, where = _open_regular(path, error)
    try:
        if st.st_size > limit:
            raise error(f"the file is {_megabytes(st.st_size)}; the limit is {_megabytes(limit)} "
                        "(raise it with GSR_SYM_MAX_BYTES)", where=where)
        chunks: list[bytes] = []
        total = 0
        while total <= limit:  # the size can change under us: never read past cap + 1
            b = os.read(fd, min(_CHUNK, limit + 1 - total))
            if not b:
                break
            chunks.append(b)
            total += len(b)
        if total > limit:
            raise error(f"the file is larger than the limit of {_megabytes(limit)} "
                        "(raise it with GSR_SYM_MAX_BYTES)", where=where)
        return b"".join(chunks)
    except OSError as exc:
        raise error(f"cannot read: {exc.strerror or exc}", where=where) from None
    finally:
        os.close(fd)


def decode(data: bytes, *, where: str, error: type[GsrError] = GsrError) -> str:
    """UTF-8 text of ``data`` (a leading byte-order mark is dropped)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise error(f"not UTF-8 text (byte {exc.start}, line {line})", where=where) from None
    return text[1:] if text.startswith("\ufeff") else text


def read_text(path: str | Path, *, cap: int | None = None, error: type[GsrError] = GsrError) -> str:
    """The UTF-8 text of a regular file (see :func:`read_bytes`)."""
    return decode(read_bytes(path, cap=cap, error=error), where=shown(os.fspath(path)), error=error)


# -- strict JSON ------------------------------------------------------------------------------------

class _Flagged(dict):
    """An object in which a key was given twice (kept to find its path after the parse)."""

    __slots__ = ("duplicate",)


class _Bad:
    """A number strict JSON refuses, kept in place to find its path after the parse."""

    __slots__ = ("why",)

    def __init__(self, why: str) -> None:
        self.why = why


def _strict_hooks(bad: list[bool]) -> dict[str, Any]:
    def pairs(items: list[tuple[str, Any]]) -> dict:
        d = dict(items)
        if len(d) != len(items):
            seen: set[str] = set()
            flagged = _Flagged(items)
            flagged.duplicate = next(k for k, _ in items if k in seen or seen.add(k))  # type: ignore[func-returns-value]
            bad[0] = True
            return flagged
        return d

    def parse_int(s: str) -> Any:
        if len(s.lstrip("-")) > MAX_INT_DIGITS:
            bad[0] = True
            return _Bad(f"an integer of {len(s.lstrip('-'))} digits (at most {MAX_INT_DIGITS} are accepted)")
        return int(s)

    def parse_float(s: str) -> Any:
        x = float(s)
        if not math.isfinite(x):
            bad[0] = True
            return _Bad(f"the number {shown(s, 40)} is too large")
        return x

    def parse_constant(s: str) -> Any:
        bad[0] = True
        return _Bad(f"'{s}' is not JSON (JSON has no NaN or Infinity)")

    return {"object_pairs_hook": pairs, "parse_int": parse_int, "parse_float": parse_float,
            "parse_constant": parse_constant}


def _find_bad(value: Any) -> tuple[str, str]:
    """(path, reason) of the first refused item, by an iterative walk (no recursion)."""
    stack: list[tuple[Any, str]] = [(value, "")]
    while stack:
        v, path = stack.pop()
        if isinstance(v, _Bad):
            return path or "(top level)", v.why
        if isinstance(v, _Flagged):
            key = f"{path}.{shown(v.duplicate, 60)}" if path else shown(v.duplicate, 60)
            return key, f"duplicate key '{shown(v.duplicate)}' (a key may appear once per object)"
        if isinstance(v, dict):
            stack.extend((x, f"{path}.{shown(str(k), 60)}" if path else shown(str(k), 60))
                         for k, x in reversed(v.items()))
        elif isinstance(v, list):
            stack.extend((x, f"{path}[{i}]") for i, x in reversed(list(enumerate(v))))
    return "(top level)", "refused"  # unreachable: a flag is set only with a marker in place


def strict_decoder() -> tuple[json.JSONDecoder, list[bool]]:
    """A decoder with :func:`loads_json`'s hooks and the flag they raise (``flag[0]``) when a value
    is refused; its ``scan_once(text, index)`` parses one value at ``index`` (C speed).  A caller
    that sees the flag set falls back to :func:`loads_json` for the error."""
    bad = [False]
    return json.JSONDecoder(**_strict_hooks(bad)), bad


def loads_json(text: str | bytes, *, where: str, error: type[GsrError] = GsrError) -> Any:
    """Parse strict JSON; errors name ``where`` (when not empty) and the line and column, or the
    path of the field."""
    bad = [False]
    try:
        with paused_gc(len(text), threshold=1 << 20):  # a large document: hundreds of thousands of containers
            value = json.loads(text, **_strict_hooks(bad))
    except json.JSONDecodeError as exc:
        raise error(f"invalid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})", where=where or None) from None
    except RecursionError:
        raise error("invalid JSON: nested too deeply", where=where or None) from None
    except (ValueError, UnicodeDecodeError) as exc:  # bytes that are not UTF-8/16/32
        raise error(f"invalid JSON: {shown(str(exc))}", where=where or None) from None
    if bad[0]:
        path, why = _find_bad(value)
        raise error(why, where=f"{where}: {path}" if where else path)
    return value


def read_json(path: str | Path, *, cap: int | None = None, error: type[GsrError] = GsrError) -> Any:
    """The strict-JSON value of a regular file (bounded read; see :func:`loads_json`)."""
    return loads_json(read_text(path, cap=cap, error=error), where=shown(os.fspath(path)), error=error)


@contextlib.contextmanager
def paused_gc(size: int, threshold: int = 2_000):
    """Pause the cyclic garbage collector while a large input (``size`` items) is built.

    Building a 100k-node graph allocates millions of containers, none of them in a cycle; the
    collector's passes over them cost a fifth of the time and grow faster than the input.
    Small inputs leave the collector alone; it is re-enabled (if it was on) on the way out.

    On the way out the objects built are moved straight to the oldest generation
    (``gc.freeze()`` then ``gc.unfreeze()``): re-enabled as they are, the collector would pass
    over the millions of new objects once per generation on the way there.  Nothing stays
    frozen, so cyclic garbage is still collected, by the next full collection."""
    if size < threshold or not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        gc.unfreeze()
        gc.enable()


def write_atomic(path: str | Path, text: str | bytes) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    data = text.encode("utf-8") if isinstance(text, str) else text
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a written file gets the usual mode
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def iter_lines(path: str | Path, *, cap: int | None = None, error: type[GsrError] = GsrError):
    """``(line number, bytes)`` of each line of a regular file, in bounded memory: a line longer
    than ``cap`` (default :func:`max_bytes`) is refused naming ``file:line`` as soon as ``cap`` + 1
    of its bytes are read (a 1.5 GB file without a newline costs ``cap`` bytes, not 1.5 GB)."""
    limit = max_bytes() if cap is None else cap
    where = shown(os.fspath(path) if isinstance(path, (str, Path)) else repr(path))
    with open_regular(path, error=error) as fh:
        lineno = 0
        while True:
            try:
                line = fh.readline(limit + 1)
            except OSError as exc:
                raise error(f"cannot read: {exc.strerror or exc}", where=where) from None
            if not line:
                return
            lineno += 1
            if len(line) > limit and not (len(line) == limit + 1 and line.endswith(b"\n")):
                raise error(f"line {lineno} is longer than the limit of {_megabytes(limit)} "
                            "(raise it with GSR_SYM_MAX_BYTES)", where=f"{where}:{lineno}")
            yield lineno, line


def read_toml(path: str | Path, *, cap: int | None = None, error: type[GsrError] = GsrError) -> dict[str, Any]:
    """The table of a TOML file, read through the bounded reader; a syntax error names the line."""
    import tomllib

    text = read_text(path, cap=cap, error=error)
    where = shown(os.fspath(path))
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"not TOML: {shown(str(exc))}", where=where) from None
    except RecursionError:
        raise error("not TOML: nested too deeply", where=where) from None


def check_output(path: str | Path, *, folder: bool, error: type[GsrError] = GsrError,
                 what: str = "") -> Path:
    """Refuse an output path before any work starts: a folder that is a file (or a file that is a
    folder, a FIFO or a device), a path under a file, a place that is not writable, a name with a
    NUL byte.  Returns the path; creates nothing."""
    label = f"cannot write {what}: " if what else "cannot write: "
    raw = os.fspath(path) if isinstance(path, (str, Path)) else repr(path)
    where = shown(raw)
    if not raw or "\x00" in raw:
        raise error(f"{label}not a usable path (empty, or it holds a NUL byte)", where=where or "''")
    p = Path(raw)

    def status(q: Path) -> os.stat_result | None:
        try:
            return os.stat(q)
        except FileNotFoundError:
            return None
        except NotADirectoryError:
            raise error(f"{label}it is under a file, not a folder", where=where) from None
        except (OSError, ValueError, UnicodeEncodeError) as exc:
            raise error(f"{label}not a usable path: {getattr(exc, 'strerror', None) or exc}", where=where) from None

    if not folder and (p.name in ("", ".", "..") or raw.endswith(("/", os.sep))):
        raise error(f"{label}it names a folder; give a file name", where=where)
    st = status(p)
    # the path as it will resolve once missing folders are made ("new/../x" is "x")
    norm = Path(os.path.normpath(os.path.abspath(raw)))
    if st is None and norm != p:
        st = status(norm)
        p = norm if st is not None else p
    if st is not None:
        if folder and not stat.S_ISDIR(st.st_mode):
            raise error(f"{label}it is a file, not a folder; give a folder (it is made if missing)", where=where)
        if not folder and stat.S_ISDIR(st.st_mode):
            raise error(f"{label}it is a folder; give a file name", where=where)
        if not folder and not stat.S_ISREG(st.st_mode):
            raise error(f"{label}it is not a regular file (a FIFO, a device or a socket); give a file name",
                        where=where)
    # the nearest existing ancestor (or the folder itself) must be a writable folder
    probe = p if (folder and st is not None) else p.parent
    while status(probe) is None and probe != probe.parent:
        probe = probe.parent
    nprobe = norm if (folder and st is not None) else norm.parent
    while status(nprobe) is None and nprobe != nprobe.parent:
        nprobe = nprobe.parent
    if probe.is_dir() and not nprobe.is_dir():
        probe = nprobe
    if not probe.is_dir():
        raise error(f"{label}it is under a file ({shown(str(probe))}), not a folder", where=where)
    if not os.access(probe, os.W_OK | os.X_OK):
        raise error(f"{label}{shown(str(probe))} is not writable", where=where)
    return p
