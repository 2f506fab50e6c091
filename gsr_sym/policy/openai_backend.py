"""The OpenAI-compatible backend: any chat-completions server (vLLM, llama.cpp, Ollama, ``transformers serve``).

Plain HTTP (``POST {base_url}/chat/completions``) through the standard library, so the policy
needs no client package.  It generates; it cannot score continuations (a chat server gives no
log-likelihood of a given text), so rank decoding is refused, and so is grammar decoding (servers
differ in how they take a grammar).
"""

from __future__ import annotations

import json
import urllib.error
import urllib.request
from dataclasses import dataclass

from gsr_sym.errors import LMError


@dataclass(frozen=True, slots=True)
class OpenAIModel:
    base_url: str
    model: str
    timeout: float = 120.0
    api_key: str = ""
    template: str | None = None
    #: what this backend cannot do (checked when a policy is made)
    can_score = False
    can_constrain = False

    def generate(self, messages: list[dict[str, str]], *, max_new_tokens: int = 24, temperature: float = 0.0,
                 seed: int = 0, grammar: str | None = None) -> str:
        if grammar is not None:
            raise LMError("grammar decoding needs a local model (hf: or smollm2)", where="openai")
        body = {"model": self.model, "messages": messages, "max_tokens": max_new_tokens,
                "temperature": temperature, "seed": seed, "stream": False}
        url = self.base_url.rstrip("/") + "/chat/completions"
        headers = {"Content-Type": "application/json"}
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        req = urllib.request.Request(url, data=json.dumps(body).encode(), headers=headers, method="POST")
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                data = json.loads(resp.read().decode("utf-8"))
        except urllib.error.HTTPError as exc:
            detail = exc.read().decode("utf-8", "replace")[:300]
            raise LMError(f"the server answered {exc.code}: {detail}", where=url) from None
        except (urllib.error.URLError, TimeoutError, OSError) as exc:
            raise LMError(f"cannot reach the server: {exc}", where=url) from None
        try:
            return (data["choices"][0]["message"]["content"] or "").strip()
        except (KeyError, IndexError, TypeError):
            raise LMError(f"not a chat-completions answer: {str(data)[:200]}", where=url) from None

    def score(self, messages: list[dict[str, str]], continuations: list[str], *, mean: bool = False) -> list[float]:
        raise LMError("rank decoding needs the model's log-likelihoods: use hf:<dir> or smollm2", where="openai")
