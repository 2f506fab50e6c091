"""The OpenAI-compatible backend: any chat-completions server (vLLM, llama.cpp, Ollama, ``transformers serve``).

Plain HTTP (``POST {base_url}/chat/completions``) through the standard library, so the policy
needs no client package.  It generates; it cannot score continuations (a chat server gives no
log-likelihood of a given text), so rank decoding is refused, and so is grammar decoding (servers
differ in how they take a grammar).

A server is untrusted input.  Each request has a **total deadline** (``timeout``, default 120 s:
connecting, sending, the status line, the headers and the whole body; a server that trickles
bytes is given up when it passes, not after one idle read), a **response-size cap**
(``max_bytes``, default 1 MB; a larger ``Content-Length`` is refused before the body is read),
and **retries with backoff** on 429 and 5xx answers (``retries``, default 2; waits 1 s, 2 s, 4 s …
or the server's ``Retry-After`` up to 30 s, each within what is left of the deadline).  All three
are options of the spec: ``openai:<url>#<model>?timeout=30&max_bytes=200000&retries=0``.  The answer
must be strict JSON in UTF-8 with a string (or null) ``choices[0].message.content``; anything else
is an :class:`~gsr_sym.errors.LMError` naming the URL, never a crash.
"""

from __future__ import annotations

import http.client
import json
import math
import socket
import threading
import time
import urllib.parse
from dataclasses import dataclass

from gsr_sym.errors import LMError, shown

DEFAULT_TIMEOUT = 120.0
DEFAULT_MAX_BYTES = 1_000_000
DEFAULT_RETRIES = 2
#: the longest wait a ``Retry-After`` header is granted (seconds)
MAX_RETRY_AFTER = 30.0


@dataclass(frozen=True, slots=True)
class OpenAIModel:
    base_url: str
    model: str
    #: total seconds for one request (connect, send, headers and the whole body)
    timeout: float = DEFAULT_TIMEOUT
    api_key: str = ""
    template: str | None = None
    #: the largest response body read (bytes)
    max_bytes: int = DEFAULT_MAX_BYTES
    #: further tries after a 429 or 5xx answer
    retries: int = DEFAULT_RETRIES
    #: what this backend cannot do (checked when a policy is made)
    can_score = False
    can_constrain = False

    def __post_init__(self) -> None:
        check_options(self.timeout, self.max_bytes, self.retries, where=self.base_url)
        u = urllib.parse.urlsplit(self.base_url)
        if u.scheme not in ("http", "https") or not u.hostname:
            raise LMError("the base URL must be http://host[:port]/path or https://…", where=shown(self.base_url))
        try:
            u.port  # noqa: B018 - raises on a bad port
        except ValueError:
            raise LMError("the base URL has a bad port", where=shown(self.base_url)) from None

    def generate(self, messages: list[dict[str, str]], *, max_new_tokens: int = 24, temperature: float = 0.0,
                 seed: int = 0, grammar: str | None = None) -> str:
        if grammar is not None:
            raise LMError("grammar decoding needs a local model (hf: or smollm2)", where="openai")
        body = {"model": self.model, "messages": messages, "max_tokens": max_new_tokens,
                "temperature": temperature, "seed": seed, "stream": False}
        url = self.base_url.rstrip("/") + "/chat/completions"
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        payload = json.dumps(body).encode()
        where = shown(url)
        delay = 1.0
        for attempt in range(self.retries + 1):
            status, raw, retry_after = _post(url, payload, headers, self.timeout, self.max_bytes, where)
            if status == 429 or 500 <= status <= 599:
                if attempt < self.retries:
                    time.sleep(min(retry_after if retry_after is not None else delay, MAX_RETRY_AFTER))
                    delay *= 2
                    continue
                raise LMError(f"the server answered {status} {self.retries + 1} time(s): "
                              f"{shown(raw.decode('utf-8', 'replace'), 200)}", where=where)
            if status != 200:
                raise LMError(f"the server answered {status}: {shown(raw.decode('utf-8', 'replace'), 200)}",
                              where=where)
            return _content(raw, where)
        raise AssertionError("unreachable")  # pragma: no cover

    def score(self, messages: list[dict[str, str]], continuations: list[str], *, mean: bool = False) -> list[float]:
        raise LMError("rank decoding needs the model's log-likelihoods: use hf:<dir> or smollm2", where="openai")


def check_options(timeout: object, max_bytes: object, retries: object, *, where: str = "openai") -> None:
    """Refuse a deadline that is not a finite number of seconds above 0 (at most a day), a size cap
    that is not a whole number from 1 to 1 GB, or retries outside 0 … 10."""
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not math.isfinite(timeout) \
            or not 0 < timeout <= 86_400:
        raise LMError(f"timeout is the seconds one request may take (above 0, at most 86400), got {shown(repr(timeout))}",
                      where=shown(where))
    if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or not 1 <= max_bytes <= 1 << 30:
        raise LMError(f"max_bytes is the largest answer read, a whole number from 1 to {1 << 30}, "
                      f"got {shown(repr(max_bytes))}", where=shown(where))
    if isinstance(retries, bool) or not isinstance(retries, int) or not 0 <= retries <= 10:
        raise LMError(f"retries is a whole number from 0 to 10, got {shown(repr(retries))}", where=shown(where))


def _post(url: str, payload: bytes, headers: dict[str, str], timeout: float, cap: int,
          where: str) -> tuple[int, bytes, float | None]:
    """(status, body, Retry-After seconds) of one POST, all of it within ``timeout`` seconds.

    A watchdog shuts the socket down at the deadline, so no read can outlive it however slowly
    the server sends; the body is read in chunks up to ``cap`` + 1 bytes."""
    u = urllib.parse.urlsplit(url)
    path = (u.path or "/") + (f"?{u.query}" if u.query else "")
    cls = http.client.HTTPSConnection if u.scheme == "https" else http.client.HTTPConnection
    deadline = time.monotonic() + timeout
    conn = cls(u.hostname, u.port, timeout=timeout)
    expired = threading.Event()

    def cut() -> None:
        expired.set()
        sock = conn.sock
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    watchdog = threading.Timer(timeout, cut)
    watchdog.daemon = True
    watchdog.start()
    try:
        conn.request("POST", path, body=payload, headers=headers)
        resp = conn.getresponse()
        length = resp.getheader("Content-Length")
        if length is not None and length.strip().isdigit() and int(length) > cap:
            raise LMError(f"the answer is {int(length)} bytes; the limit is {cap} (raise it with the spec's "
                          "max_bytes option)", where=where)
        chunks: list[bytes] = []
        total = 0
        while total <= cap:
            b = resp.read1(min(1 << 16, cap + 1 - total)) if hasattr(resp, "read1") else resp.read(1 << 16)
            if not b:
                break
            chunks.append(b)
            total += len(b)
            if time.monotonic() > deadline:
                expired.set()
                break
        if expired.is_set():
            raise TimeoutError
        if total > cap:
            raise LMError(f"the answer is larger than the limit of {cap} bytes (raise it with the spec's "
                          "max_bytes option)", where=where)
        if length is not None and length.strip().isdigit() and total < int(length):
            raise LMError(f"the answer was cut short ({total} bytes of the {int(length)} it announced)", where=where)
        retry_after = _seconds(resp.getheader("Retry-After"))
        return resp.status, b"".join(chunks), retry_after
    except LMError:
        raise
    except (TimeoutError, socket.timeout):
        raise LMError(f"no complete answer within the deadline of {timeout:g} s (the spec's timeout option)",
                      where=where) from None
    except http.client.IncompleteRead as exc:
        raise LMError(f"the answer was cut short ({len(exc.partial)} bytes of the {exc.expected + len(exc.partial)} "
                      "it announced)", where=where) from None
    except (http.client.HTTPException, OSError, ValueError) as exc:
        if expired.is_set():
            raise LMError(f"no complete answer within the deadline of {timeout:g} s (the spec's timeout option)",
                          where=where) from None
        raise LMError(f"cannot reach the server: {shown(str(exc) or type(exc).__name__, 200)}", where=where) from None
    finally:
        watchdog.cancel()
        conn.close()


def _seconds(value: str | None) -> float | None:
    try:
        x = float(value) if value is not None else None
    except ValueError:
        return None
    return x if x is not None and math.isfinite(x) and x >= 0 else None


def _content(raw: bytes, where: str) -> str:
    """The reply text of a chat-completions answer (strict JSON, UTF-8), or an LMError saying what is wrong."""
    from gsr_sym._io import decode, loads_json

    data = loads_json(decode(raw, where=where, error=LMError), where=where, error=LMError)
    try:
        choice = data["choices"][0]
        content = choice["message"]["content"]
    except (KeyError, IndexError, TypeError):
        raise LMError(f"not a chat-completions answer (no choices[0].message.content): {shown(str(data), 200)}",
                      where=where) from None
    if content is None:
        return ""
    if not isinstance(content, str):
        raise LMError(f"choices[0].message.content is {type(content).__name__}, not a string", where=where)
    return content.strip()
