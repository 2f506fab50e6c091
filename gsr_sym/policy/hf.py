"""The transformers backend: a causal LM from a folder (a saved LoRA adapter loads over its base).

It generates a reply (greedy, or sampled under a seed), generates under a grammar (xgrammar's
logits processor), and scores continuations by log-likelihood for rank decoding.  Scoring runs
the prompt once and reuses its KV cache for every candidate: the candidates go through the model
in batches that read the prompt's keys and values instead of recomputing them.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gsr_sym.errors import LMError

#: How many bytes of expanded KV cache one scoring batch may hold.
_CACHE_BUDGET = 256 << 20


def set_threads() -> None:
    """One torch thread unless ``GSR_SYM_TORCH_THREADS`` says otherwise: two torch jobs on two cores with two
    threads each ran 5-20x slower than with one."""
    import torch

    text = os.environ.get("GSR_SYM_TORCH_THREADS", "1").strip()  # junk ("lots", "0", "²") means 1
    n = int(text) if text.isascii() and text.isdigit() and 0 < len(text) <= 4 and int(text) > 0 else 1
    if torch.get_num_threads() != n:
        torch.set_num_threads(n)


@dataclass(eq=False)
class HFModel:
    """A loaded model and tokenizer, with the prompt conventions the policy needs."""

    model: Any
    tokenizer: Any
    path: str
    #: the prompt template the model was trained with (``gsr_policy.json``), if any
    template: str | None = None
    _grammars: dict = field(default_factory=dict)

    # -- text ----------------------------------------------------------------------------------
    def prompt_ids(self, messages: list[dict[str, str]]) -> list[int]:
        tok = self.tokenizer
        if tok.chat_template:
            ids = tok.apply_chat_template(messages, add_generation_prompt=True, tokenize=True, return_dict=True)
            return list(ids["input_ids"])
        text = "\n\n".join(m["content"] for m in messages) + "\n"
        return tok(text, add_special_tokens=True)["input_ids"]

    @property
    def end_text(self) -> str:
        """What closes an answer: the end-of-turn token (``<|im_end|>``) or the eos token."""
        return self.tokenizer.eos_token or ""

    # -- generation ----------------------------------------------------------------------------
    def generate(self, messages: list[dict[str, str]], *, max_new_tokens: int = 24, temperature: float = 0.0,
                 seed: int = 0, grammar: str | None = None) -> str:
        import torch

        set_threads()
        ids = torch.tensor([self.prompt_ids(messages)])
        kwargs: dict[str, Any] = {"max_new_tokens": max_new_tokens, "pad_token_id": self._pad_id()}
        if temperature > 0:
            torch.manual_seed(seed)
            kwargs |= {"do_sample": True, "temperature": temperature, "top_p": 1.0, "top_k": 0}
        else:
            kwargs |= {"do_sample": False, "temperature": None, "top_p": None, "top_k": None}
        if grammar is not None:
            import xgrammar as xgr

            kwargs["logits_processor"] = [xgr.contrib.hf.LogitsProcessor(self._compiled(grammar))]
        eos = [self.tokenizer.eos_token_id] if self.tokenizer.eos_token_id is not None else []
        with torch.inference_mode():
            out = self.model.generate(ids, attention_mask=torch.ones_like(ids), eos_token_id=eos or None,
                                      **kwargs)
        return self.tokenizer.decode(out[0, ids.shape[1]:], skip_special_tokens=True).strip()

    def _pad_id(self) -> int:
        tok = self.tokenizer
        return tok.pad_token_id if tok.pad_token_id is not None else (tok.eos_token_id or 0)

    def _compiled(self, grammar: str) -> Any:
        hit = self._grammars.get(grammar)
        if hit is None:
            import xgrammar as xgr

            if "compiler" not in self._grammars:
                info = xgr.TokenizerInfo.from_huggingface(self.tokenizer,
                                                          vocab_size=self.model.get_output_embeddings().weight.shape[0])
                self._grammars["compiler"] = xgr.GrammarCompiler(info)
            if len(self._grammars) > 64:  # one grammar per scene's id set; keep a few
                self._grammars = {"compiler": self._grammars["compiler"]}
            hit = self._grammars[grammar] = self._grammars["compiler"].compile_grammar(grammar)
        return hit

    # -- scoring -------------------------------------------------------------------------------
    def score(self, messages: list[dict[str, str]], continuations: Sequence[str], *, mean: bool = False) -> list[float]:
        """The log-likelihood of each continuation (followed by the end-of-turn token) after the prompt;
        ``mean``: per token."""
        import torch

        set_threads()
        if not continuations:
            return []
        tok = self.tokenizer
        prompt = torch.tensor([self.prompt_ids(messages)])
        conts = [tok(c + self.end_text, add_special_tokens=False)["input_ids"] for c in continuations]
        with torch.inference_mode():
            out = self.model(prompt, use_cache=True)
            first = torch.log_softmax(out.logits[0, -1].float(), -1)
            cache = _out_cache(out)
            per = _cache_bytes(cache) or 1
            batch = max(1, min(len(conts), _CACHE_BUDGET // per))
            scores: list[float] = []
            for i in range(0, len(conts), batch):
                scores += self._score_batch(cache, first, prompt.shape[1], conts[i:i + batch])
        if mean:
            scores = [s / len(c) for s, c in zip(scores, conts)]
        return scores

    def _score_batch(self, cache: Any, first: Any, n_prompt: int, conts: list[list[int]]) -> list[float]:
        import copy

        import torch

        width = max(len(c) for c in conts)
        pad = self._pad_id()
        ids = torch.tensor([c + [pad] * (width - len(c)) for c in conts])
        mask = torch.tensor([[1] * len(c) + [0] * (width - len(c)) for c in conts])
        full_mask = torch.cat([torch.ones(len(conts), n_prompt, dtype=mask.dtype), mask], 1)
        past = copy.deepcopy(cache)
        past.batch_repeat_interleave(len(conts))
        logits = self.model(ids, attention_mask=full_mask, use_cache=True, **{_cache_kw(self.model): past}).logits.float()
        logp = torch.log_softmax(logits, -1)
        out = []
        for b, c in enumerate(conts):
            total = float(first[c[0]])
            for j in range(1, len(c)):
                total += float(logp[b, j - 1, c[j]])
            out.append(total)
        return out


def _cache_kw(model: Any) -> str:
    """transformers 5.27 renamed the ``past_key_values`` argument to ``cache``; older versions take the old name."""
    import inspect

    return "cache" if "cache" in inspect.signature(model.forward).parameters else "past_key_values"


def _out_cache(out: Any) -> Any:
    cache = getattr(out, "cache", None)
    return cache if cache is not None else out.past_key_values


def _cache_bytes(cache: Any) -> int:
    total = 0
    for layer in getattr(cache, "layers", ()):
        for t in (getattr(layer, "keys", None), getattr(layer, "values", None)):
            if t is not None and hasattr(t, "numel"):
                total += t.numel() * t.element_size()
    return total


def _json_object(path: Path) -> None:
    """Refuse a transformers config file that is not a regular file of at most 16 MB holding a JSON
    object (plain JSON, as transformers reads it: its configs hold 31-digit integers)."""
    import json

    from gsr_sym._io import read_text
    from gsr_sym.errors import shown

    text = read_text(path, cap=16 << 20, error=LMError)
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise LMError(f"invalid JSON: {shown(str(exc), 120)}", where=shown(str(path))) from None
    if not isinstance(data, dict):
        raise LMError(f"expected a JSON object, got {type(data).__name__}", where=shown(str(path)))


def load(path: str | Path) -> HFModel:
    """A model folder: a full checkpoint, or a peft LoRA adapter (``adapter_config.json``) over its base.

    The folder and its policy and config files are checked first (bounded reads), before torch is imported."""
    from gsr_sym._io import read_json
    from gsr_sym.errors import shown

    folder = Path(path)
    try:
        is_dir = folder.is_dir()
    except (OSError, ValueError):
        is_dir = False
    if not is_dir:
        raise LMError("no such model folder", where=shown(str(folder)))
    template = None
    meta = folder / "gsr_policy.json"
    if os.path.lexists(meta):
        data = read_json(meta, cap=1 << 20, error=LMError)
        if not isinstance(data, dict):
            raise LMError(f"expected a JSON object, got {type(data).__name__}", where=shown(str(meta)))
        template = data.get("template")
        if template is not None and (not isinstance(template, str) or not template.strip()):
            raise LMError(f"template must be a template name or a .toml path, got {shown(repr(template), 80)}",
                          where=f"{shown(str(meta))}: template")
    for name in ("config.json", "adapter_config.json", "tokenizer_config.json", "generation_config.json"):
        if os.path.lexists(folder / name):  # read by transformers: first through the bounded reader
            _json_object(folder / name)
    import torch
    from transformers import AutoModelForCausalLM, AutoTokenizer

    set_threads()
    try:
        if (folder / "adapter_config.json").is_file():
            from peft import AutoPeftModelForCausalLM

            model = AutoPeftModelForCausalLM.from_pretrained(str(folder), dtype=torch.float32)
            model = model.merge_and_unload()
        else:
            model = AutoModelForCausalLM.from_pretrained(str(folder), dtype=torch.float32)
        tok = AutoTokenizer.from_pretrained(str(folder))
    except (OSError, ValueError, KeyError, TypeError, AttributeError, IndexError, RuntimeError, ImportError,
            MemoryError) as exc:
        raise LMError(f"cannot load the model: {type(exc).__name__}: {shown(str(exc), 200)}",
                      where=shown(str(folder))) from None
    model.eval()
    return HFModel(model, tok, str(folder), template)
