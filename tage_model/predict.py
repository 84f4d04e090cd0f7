"""Inference: ``Parser.from_pretrained(folder).parse(text)`` returns a :class:`tage_data.model.Instruction`.

Predicted instructions carry the tasks, their arguments and one grounding layer (BIO tags from the
grounding head). Modifiers are outside the model's scope: predictions have none (the corpus keeps them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import torch

from tage_data.cli.options import Precision
from tage_data.errors import InputError
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Task, tokenize
from tage_data.suggestions import (SuggestedArgument, SuggestedChunk, SuggestedTask, SuggestionLayer, SuggestionModel,
                                   layer_score)

from .calibration import BatchScores, Calibration, Temperatures, batch_scores, unique_arguments
from .data import Example, Labels, collate, example_from_text


def repair_bio(tags: list[str]) -> list[str]:
    """A stray ``I-x`` (not after ``B-x`` / ``I-x``) becomes ``B-x``, so predicted layers always validate. Our
    models' tags are valid already (model.bio_tags); this guards any other producer of a prediction dict."""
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
        arguments = tuple(Argument(span=Span(start=a, end=b), type=labels.argument_types[at])
                          for a, b, at, _ in unique_arguments(args))
        tasks.append(Task(span=Span(start=s, end=e), type=labels.task_types[ty], arguments=arguments))
    tags = repair_bio([labels.tags[i] for i in pred["tags"]])
    return Instruction(id=id, text=text, tokens=tuple(tokens), tasks=tuple(tasks), split=split, annotator=annotator,
                       grounding=(GroundingLayer(vocabulary=labels.vocabulary, tags=tuple(tags)),))


def _score(log_confidence: float) -> float:
    return round(min(1.0, math.exp(log_confidence)), 4)


def to_suggestions(pred: dict, labels: Labels, scores: BatchScores, b: int, model: SuggestionModel) -> SuggestionLayer:
    """The suggestion layer of example ``b`` of a batch parsed with ``distributions``: the elements of
    :func:`to_instruction`, each with its score (see :mod:`tage_model.calibration`)."""
    from tage_data.grounding import chunks

    task_lc, arg_lc = scores.task.tolist(), scores.argument.tolist()
    tasks = []
    for (s, e, ty, args), row, rows in zip(pred["tasks"], pred["task_rows"], pred["argument_rows"]):
        arguments = tuple(SuggestedArgument(span=Span(start=a, end=z), type=labels.argument_types[at],
                                            score=_score(arg_lc[r]))
                          for a, z, at, r in unique_arguments(args, rows))
        tasks.append(SuggestedTask(span=Span(start=s, end=e), type=labels.task_types[ty], score=_score(task_lc[row]),
                                   arguments=arguments))
    tags = repair_bio([labels.tags[i] for i in pred["tags"]])
    index = {t: i for i, t in enumerate(labels.tags)}
    ids = torch.tensor([index[t] for t in tags], dtype=torch.long, device=scores.tokens.device)
    picked = scores.tokens[b, : len(tags)].gather(1, ids[:, None]).squeeze(1).tolist() if tags else []
    found = tuple(SuggestedChunk(span=c.span, label=c.label, score=_score(sum(picked[c.start: c.end + 1])))
                  for c in chunks(tags))
    return SuggestionLayer(model=model, score=layer_score(tasks, found), vocabulary=labels.vocabulary,
                           tasks=tuple(tasks), chunks=found)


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
    def __init__(self, model, tokenizer, cfg, labels: Labels, name: str = "tage-model", folder: Path | None = None,
                 calibration: Calibration | None = None):
        self.model, self.tokenizer, self.cfg, self.labels, self.name = model, tokenizer, cfg, labels, name
        self.folder, self.calibration = folder, calibration
        self._sha256: str | None = calibration.weights_sha256 if calibration else None

    @classmethod
    def from_pretrained(cls, folder: str | Path, threads: int | None = None, precision: str = "auto") -> "Parser":
        """A parser for a trained model folder. ``threads``: torch CPU threads (None or 0: torch's default,
        one per core); ``precision``: of the encoder, see :func:`encoder_dtype`. The folder's
        ``calibration.json``, when there is one, gives the temperatures of the scores."""
        from .calibration import CALIBRATION_FILE, load_calibration
        from .checkpoint import load_model, weights_sha256

        dtype = encoder_dtype(precision)
        if threads:
            torch.set_num_threads(threads)
        folder = Path(folder)
        model, tokenizer, cfg, labels = load_model(folder)
        model.encoder.bert.to(dtype)
        calibration = load_calibration(folder)
        if calibration is not None and calibration.weights_sha256 != weights_sha256(folder):
            raise InputError("the calibration was fitted for other weights", file=str(folder / CALIBRATION_FILE),
                             fix=f"fit it again: tage calibrate --model {folder} --corpus DEV-CORPUS")
        return cls(model, tokenizer, cfg, labels, name=f"tage-model:{folder.name}", folder=folder,
                   calibration=calibration)

    @property
    def encoder_dtype(self) -> torch.dtype:
        return next(self.model.encoder.bert.parameters()).dtype

    @property
    def temperatures(self) -> Temperatures:
        return self.calibration.temperatures if self.calibration else Temperatures()

    @property
    def weights_sha256(self) -> str:
        if self._sha256 is None:
            from .checkpoint import weights_sha256

            if self.folder is None:
                raise ValueError("a parser built in memory has no weights file to name")
            self._sha256 = weights_sha256(self.folder)
        return self._sha256

    def identity(self, name: str | None = None) -> SuggestionModel:
        """The model as a suggestion layer names it: ``name`` (default: the run folder and the model folder,
        e.g. ``tage-model:household/best``), the sha256 of its weights, whether its scores are calibrated."""
        if name is None:
            name = f"tage-model:{self.folder.parent.name}/{self.folder.name}" if self.folder else self.name
        return SuggestionModel(name=name, sha256=self.weights_sha256, calibrated=self.calibration is not None)

    def parse_batch(self, examples: list[Example], distributions: bool = False):
        """The model's parse of one batch (a dict per example; with ``distributions`` also what the choices were
        made from, see :meth:`tage_model.model.TagE.parse`)."""
        batch = collate(examples, self.tokenizer, self.cfg.encoder.pooling, self.cfg.encoder.max_subwords)
        if distributions and self.cfg.model.kind != "tage":
            raise InputError(f"confidence scores need a tagE model; this one is model.kind={self.cfg.model.kind!r}",
                             fix="use a model trained with model.kind=tage (the baseline has no span distributions)")
        batch = batch.to(next(self.model.parameters()).device)
        with torch.inference_mode():
            return self.model.parse(batch, distributions=True) if distributions else self.model.parse(batch)

    def parse(self, text: str, id: str = "input") -> Instruction:
        return self.parse_many([text], ids=[id])[0]

    def batches(self, texts: Sequence[str], ids: Sequence[str] | None = None, batch_size: int = 64):
        """(input positions, examples) per batch: instructions of similar length together (they pad less)."""
        ids = list(ids) if ids is not None else [f"input/{i + 1:04d}" for i in range(len(texts))]
        for i, t in enumerate(texts):
            if not tokenize(t):
                raise InputError(f"instruction {ids[i]} is empty", fix="give a non-empty instruction")
        order = sorted(range(len(texts)), key=lambda i: len(texts[i].split()))
        for k in range(0, len(order), batch_size):
            idx = order[k: k + batch_size]
            yield idx, [example_from_text(texts[i], ids[i]) for i in idx]

    def parse_many(self, texts: Sequence[str], ids: Sequence[str] | None = None, batch_size: int = 64) -> list[Instruction]:
        out: list[Instruction | None] = [None] * len(texts)  # results go back in input order
        for idx, chunk in self.batches(texts, ids, batch_size):
            for i, ex, pred in zip(idx, chunk, self.parse_batch(chunk)):
                out[i] = to_instruction(pred, self.labels, id=ex.id, text=texts[i], tokens=ex.tokens, annotator=self.name)
        return out

    def parse_scored(self, texts: Sequence[str], ids: Sequence[str] | None = None, batch_size: int = 64,
                     model: SuggestionModel | None = None) -> list[tuple[Instruction, SuggestionLayer]]:
        """Each parse with its suggestion layer (the same elements, with their scores), in input order.
        ``model``: how the layers name the model (default :meth:`identity`)."""
        model = model or self.identity()
        temps = self.temperatures
        out: list = [None] * len(texts)
        for idx, chunk in self.batches(texts, ids, batch_size):
            preds, dists = self.parse_batch(chunk, distributions=True)
            scores = batch_scores(dists, temps)
            for b, (i, ex, pred) in enumerate(zip(idx, chunk, preds)):
                ins = to_instruction(pred, self.labels, id=ex.id, text=texts[i], tokens=ex.tokens, annotator=self.name)
                out[i] = (ins, to_suggestions(pred, self.labels, scores, b, model))
        return out

    def parse_instructions(self, gold: Sequence[Instruction], batch_size: int = 64) -> list[Instruction]:
        """Predictions for the texts of existing instructions, keeping their ids and splits."""
        preds = self.parse_many([" ".join(g.tokens) for g in gold], [g.id for g in gold], batch_size)
        return [p.model_copy(update={"split": g.split, "text": g.text}) for p, g in zip(preds, gold)]
