"""Inference: ``Parser.from_pretrained(folder).parse(text)`` returns a :class:`tage_data.model.Instruction`.

Predicted instructions carry the tasks, their arguments and one grounding layer (BIO tags from the
grounding head). Modifiers are outside the model's scope: predictions have none (the corpus keeps them).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from pathlib import Path

import torch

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


@contextlib.contextmanager
def _native_kernels():
    previous = torch.backends.mkldnn.enabled
    torch.backends.mkldnn.enabled = False
    try:
        yield
    finally:
        torch.backends.mkldnn.enabled = previous


class Parser:
    def __init__(self, model, tokenizer, cfg, labels: Labels, name: str = "tage-model"):
        self.model, self.tokenizer, self.cfg, self.labels, self.name = model, tokenizer, cfg, labels, name

    @classmethod
    def from_pretrained(cls, folder: str | Path, threads: int | None = None) -> "Parser":
        from .checkpoint import load_model

        if threads:
            torch.set_num_threads(threads)
        model, tokenizer, cfg, labels = load_model(folder)
        return cls(model, tokenizer, cfg, labels, name=f"tage-model:{Path(folder).name}")

    def _run(self, examples: list[Example]) -> list[dict]:
        batch = collate(examples, self.tokenizer, self.cfg.encoder.pooling, self.cfg.encoder.max_subwords)
        # oneDNN's LSTM kernels carry a fixed cost per call that dominates these small decoder LSTMs on CPU
        # (measured about 2x slower than the native kernels), so inference runs the native ones.
        with torch.inference_mode(), _native_kernels():
            return self.model.parse(batch)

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
