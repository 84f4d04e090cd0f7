"""Inference: ``Parser.from_pretrained(folder).parse(text)`` returns a :class:`tage_data.model.Instruction`.

Predicted instructions carry the tasks, their arguments and one grounding layer (BIO tags from the
grounding head). Modifiers are outside the model's scope: predictions have none (the corpus keeps them).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import torch

from tage_data.cli.options import Precision
from tage_data.errors import InputError
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Task, tokenize

from .data import Example, Labels, collate, example_from_text


def repair_bio(tags: list[str]) -> list[str]:
    """A stray ``I-x`` (not after ``B-x`` / ``I-x``) becomes ``B-x``, so predicted layers always validate."""
    out, prev = [], "O"
    for t in tags:
        if t.startswith("I-") and prev not in (f"B-{t[2:]}", t):
            t = "B-" + t[2:]
        out.append(t)
        prev = t
    return out


def to_instruction(pred: dict, labels: Labels, *, id: str, text: str, tokens: Sequence[str],
                   split: str | None = None, annotator: str = "tage-model") -> Instruction:
    tasks = []
    for s, e, ty, args in pred["tasks"]:
        seen, arguments = set(), []
        for a in args:
            if a not in seen:  # the same (span, type) twice in one task says nothing new
                seen.add(a)
                arguments.append(Argument(span=Span(start=a[0], end=a[1]), type=labels.argument_types[a[2]]))
        tasks.append(Task(span=Span(start=s, end=e), type=labels.task_types[ty], arguments=tuple(arguments)))
    tags = repair_bio([labels.tags[i] for i in pred["tags"]])
    return Instruction(id=id, text=text, tokens=tuple(tokens), tasks=tuple(tasks), split=split, annotator=annotator,
                       grounding=(GroundingLayer(vocabulary=labels.vocabulary, tags=tuple(tags)),))


PRECISIONS = tuple(p.value for p in Precision)


def _cpu_capabilities() -> dict:
    """What torch's cpuinfo found on this CPU (empty where this torch cannot say)."""
    try:
        return dict(torch.cpu.get_capabilities())
    except (AttributeError, RuntimeError):
        return {}


def native_bfloat16() -> bool:
    """Whether bfloat16 is the faster encoder precision here: only where the CPU has AMX (bfloat16 matrix
    units, which oneDNN uses for the encoder's matrix products).

    AVX-512 alone, even with AVX512_BF16, is not enough: measured on a 2-core Xeon with AVX-512 and no AMX
    (issue 16), the batched parse ran at 35-60 instructions/s with the encoder in bfloat16 against 73-87/s in
    float32. So without AMX, ``auto`` means float32."""
    caps = _cpu_capabilities()
    return bool(caps.get("amx_bf16") and caps.get("amx_tile")) and torch.backends.mkldnn.is_available()


def encoder_dtype(precision: str | Precision) -> torch.dtype:
    """The dtype the encoder runs in at inference; the decoders always run in float32.

    ``auto`` is bfloat16 where :func:`native_bfloat16` says it is faster (AMX), else float32.
    benchmarks/RESULTS.md gives the speed and the test F1 of both."""
    precision = getattr(precision, "value", precision)  # a Precision or its name
    if precision not in PRECISIONS:
        raise InputError(f"unknown precision {precision!r}", fix="use " + ", ".join(PRECISIONS))
    if precision == "auto":
        return torch.bfloat16 if native_bfloat16() else torch.float32
    return getattr(torch, precision)


def predict_instructions(model_dir: str | Path, instructions: Sequence[Instruction], *, threads: int = 0,
                         precision: str | Precision = "auto") -> tuple[list[Instruction], dict]:
    """The ``tage.predictors`` entry point ``tage-model`` (used by ``tage evaluate --model``): predictions for
    the texts of ``instructions``, keeping their ids and splits, and what ran (``folder``, ``encoder_dtype``)."""
    parser = Parser.from_pretrained(model_dir, threads=threads, precision=precision)
    preds = parser.parse_instructions(instructions)
    return preds, {"folder": str(model_dir), "encoder_dtype": str(parser.encoder_dtype).removeprefix("torch.")}


class Parser:
    def __init__(self, model, tokenizer, cfg, labels: Labels, name: str = "tage-model"):
        self.model, self.tokenizer, self.cfg, self.labels, self.name = model, tokenizer, cfg, labels, name

    @classmethod
    def from_pretrained(cls, folder: str | Path, threads: int | None = None, precision: str = "auto") -> "Parser":
        """A parser for a trained model folder. ``threads``: torch CPU threads (None or 0: torch's default,
        one per core); ``precision``: of the encoder, see :func:`encoder_dtype`."""
        from .checkpoint import load_model

        dtype = encoder_dtype(precision)
        if threads:
            torch.set_num_threads(threads)
        model, tokenizer, cfg, labels = load_model(folder)
        model.encoder.bert.to(dtype)
        return cls(model, tokenizer, cfg, labels, name=f"tage-model:{Path(folder).name}")

    @property
    def encoder_dtype(self) -> torch.dtype:
        return next(self.model.encoder.bert.parameters()).dtype

    def _run(self, examples: list[Example]) -> list[dict]:
        batch = collate(examples, self.tokenizer, self.cfg.encoder.pooling, self.cfg.encoder.max_subwords)
        with torch.inference_mode():
            return self.model.parse(batch.to(next(self.model.parameters()).device))

    def parse(self, text: str, id: str = "input") -> Instruction:
        return self.parse_many([text], ids=[id])[0]

    def parse_many(self, texts: Sequence[str], ids: Sequence[str] | None = None, batch_size: int = 64) -> list[Instruction]:
        ids = list(ids) if ids is not None else [f"input/{i + 1:04d}" for i in range(len(texts))]
        for i, t in enumerate(texts):
            if not tokenize(t):
                raise InputError(f"instruction {ids[i]} is empty", fix="give a non-empty instruction")
        # Batches of similar length pad less; results go back in input order.
        order = sorted(range(len(texts)), key=lambda i: len(texts[i].split()))
        out: list[Instruction | None] = [None] * len(texts)
        for k in range(0, len(order), batch_size):
            idx = order[k: k + batch_size]
            chunk = [example_from_text(texts[i], ids[i]) for i in idx]
            for i, ex, pred in zip(idx, chunk, self._run(chunk)):
                out[i] = to_instruction(pred, self.labels, id=ex.id, text=texts[i], tokens=ex.tokens, annotator=self.name)
        return out

    def parse_instructions(self, gold: Sequence[Instruction], batch_size: int = 64) -> list[Instruction]:
        """Predictions for the texts of existing instructions, keeping their ids and splits."""
        preds = self.parse_many([" ".join(g.tokens) for g in gold], [g.id for g in gold], batch_size)
        return [p.model_copy(update={"split": g.split, "text": g.text}) for p, g in zip(preds, gold)]
