"""A small byte-level BPE tokenizer with a ChatML template, trained on the run's own texts.

A model built from a config (no hub download) needs a tokenizer; this one is trained in a few
seconds on the training samples.  The chat template marks the assistant turn with
``{% generation %}`` so TRL's ``assistant_only_loss`` works, and ``<|im_end|>`` is an added
(special) token, the end of every turn, so that generation stops there.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

SPECIALS = ("<|pad|>", "<|im_start|>", "<|im_end|>")

#: ChatML, the template of SmolLM2 and Qwen3, with the assistant content in generation markers.
CHAT_TEMPLATE = (
    "{% for message in messages %}"
    "{% if message['role'] == 'assistant' %}"
    "{{ '<|im_start|>assistant\n' }}{% generation %}{{ message['content'] + '<|im_end|>' }}{% endgeneration %}"
    "{{ '\n' }}"
    "{% else %}"
    "{{ '<|im_start|>' + message['role'] + '\n' + message['content'] + '<|im_end|>\n' }}"
    "{% endif %}"
    "{% endfor %}"
    "{% if add_generation_prompt %}{{ '<|im_start|>assistant\n' }}{% endif %}"
)


#: pre-tokenizers: "bytelevel" (GPT-2's: ``blue_cube_2`` is split at ``_`` and digits before BPE),
#: "ids" (split only at spaces, ``:`` and ``,``, so BPE may learn a scene id as one token) or
#: "idtail" (as "ids", but an id's first word is split from the rest: `` blue`` + ``_cube_2``, so the
#: colour is a token shared by every id of that colour and the rest of the id may be one token)
PRETOKENIZERS = ("bytelevel", "ids", "idtail")
_SPLITS = {"ids": r" ?[^\s:,]+|[:,]|\s+", "idtail": r" ?[^\s:,_]+|_[^\s:,]+|[:,]|\s+"}


def train_tokenizer(texts: Iterable[str], *, vocab_size: int = 1024, out: str | Path | None = None,
                    pretokenizer: str = "bytelevel"):
    """A ``PreTrainedTokenizerFast`` trained on ``texts`` (saved to ``out`` when given)."""
    from tokenizers import Regex, Tokenizer, decoders, models, pre_tokenizers, trainers
    from transformers import PreTrainedTokenizerFast

    tok = Tokenizer(models.BPE())
    if pretokenizer in _SPLITS:
        tok.pre_tokenizer = pre_tokenizers.Sequence([
            pre_tokenizers.Split(Regex(_SPLITS[pretokenizer]), behavior="isolated"),
            pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)])
    elif pretokenizer == "bytelevel":
        tok.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    else:
        raise ValueError(f"unknown pretokenizer '{pretokenizer}'; known: {', '.join(PRETOKENIZERS)}")
    tok.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(vocab_size=vocab_size, special_tokens=list(SPECIALS), show_progress=False,
                                  initial_alphabet=pre_tokenizers.ByteLevel.alphabet())
    tok.train_from_iterator(texts, trainer=trainer)
    fast = PreTrainedTokenizerFast(tokenizer_object=tok, pad_token="<|pad|>", eos_token="<|im_end|>",
                                   bos_token=None, unk_token=None)
    fast.chat_template = CHAT_TEMPLATE
    if out is not None:
        fast.save_pretrained(str(out))
    return fast
