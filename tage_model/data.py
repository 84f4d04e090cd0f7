"""Canonical corpus -> tensors.

An :class:`Instruction` becomes an :class:`Example` (integer targets over whitespace tokens), and
:func:`collate` turns a list of examples into one padded :class:`Batch`. Every target tensor comes with a
mask; the model multiplies losses by these masks, so padding never contributes.

Targets follow the paper: the task sequence ends with an ``EOS`` task, and each task's argument sequence
ends with an ``EOS`` argument (label 0 in both label lists); EOS steps carry a type target but no span.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import torch

from tage_data.errors import InputError
from tage_data.inventory import DEFAULT_VOCABULARY, load_inventory, load_vocabulary
from tage_data.model import Instruction, Status
from tage_data.corpus import iter_records
from tage_data.text import comma_list, identity_key

EOS = "EOS"


@dataclass(frozen=True)
class Labels:
    """The label inventories a model is trained with (saved as ``inventories.json`` beside the weights)."""

    task_types: tuple[str, ...]  # EOS first
    argument_types: tuple[str, ...]  # EOS first
    tags: tuple[str, ...]  # BIO grounding tags, "O" first
    vocabulary: str  # name@version of the grounding layer

    @classmethod
    def default(cls, vocabulary: str = DEFAULT_VOCABULARY) -> "Labels":
        inv = load_inventory()
        voc = load_vocabulary(vocabulary)
        return cls((EOS, *inv.task_types), (EOS, *inv.argument_types), tuple(voc.tags), voc.key)

    def to_json(self) -> str:
        return json.dumps({"task_types": self.task_types, "argument_types": self.argument_types,
                           "tags": self.tags, "vocabulary": self.vocabulary}, indent=2) + "\n"

    @classmethod
    def from_file(cls, path: Path) -> "Labels":
        d = json.loads(Path(path).read_text(encoding="utf-8"))
        return cls(tuple(d["task_types"]), tuple(d["argument_types"]), tuple(d["tags"]), d["vocabulary"])


@dataclass
class Example:
    tokens: list[str]
    tasks: list[tuple[int, int, int]]  # (start, end, task label)
    arguments: list[list[tuple[int, int, int]]]  # per task: (start, end, argument label)
    tags: list[int]  # one grounding tag per token
    id: str = ""
    grounded: bool = True  # False: no grounding layer to learn from (``ungrounded = "unknown"``); tags are all O


class Skip(Exception):
    """An instruction the model cannot learn from (a type outside the inventory); the reason is the message."""


def encode_instruction(ins: Instruction, labels: Labels, ungrounded: str = "outside") -> Example:
    """The model's targets for one instruction. An instruction without a layer of ``labels.vocabulary`` has every
    word outside an object (``ungrounded = "outside"``), or no grounding target at all (``"unknown"``: its
    grounding was not annotated, e.g. instructions grounded only against another detector's vocabulary)."""
    inv = load_inventory()
    t_index = {n: i for i, n in enumerate(labels.task_types)}
    a_index = {n: i for i, n in enumerate(labels.argument_types)}
    g_index = {n: i for i, n in enumerate(labels.tags)}

    def label(name: str, kind: str, index: dict[str, int]) -> int:
        canon = inv.canonical_type(name, kind) or name
        if canon not in index or canon == EOS:
            raise Skip(f"{kind} type {name!r} is not in the inventory")
        return index[canon]

    tasks, arguments = [], []
    for t in ins.tasks:
        tasks.append((t.span.start, t.span.end, label(t.type, "task", t_index)))
        arguments.append([(a.span.start, a.span.end, label(a.type, "argument", a_index)) for a in t.arguments])
    layer = ins.layer(labels.vocabulary)
    if layer is None:
        tags = [0] * len(ins.tokens)
        if ungrounded == "unknown":
            return Example(list(ins.tokens), tasks, arguments, tags, ins.id, grounded=False)
    else:
        unknown = [t for t in layer.tags if t not in g_index]
        if unknown:
            raise Skip(f"grounding tag {unknown[0]!r} is not in {labels.vocabulary}")
        tags = [g_index[t] for t in layer.tags]
    return Example(list(ins.tokens), tasks, arguments, tags, ins.id)


def load_examples(corpus: str | Path, splits: str | Iterable[str] | None, labels: Labels,
                  skipped: list[str] | None = None, statuses: frozenset[Status] | None = None,
                  ungrounded: str = "outside", no_layer: list[str] | None = None,
                  exclude_texts: frozenset[str] = frozenset(), excluded: list[str] | None = None) -> list[Example]:
    """Examples of some splits (a name, a comma list or names, in the corpus's order; ``None``: every
    instruction) and, when given, of these statuses only. Instructions whose text's
    :func:`~tage_data.text.identity_key` is in ``exclude_texts`` are left out (their ids go to ``excluded``),
    those that cannot be encoded go to ``skipped``, the ids of those without a layer of the labels' vocabulary to
    ``no_layer``; ``ungrounded``: see :func:`encode_instruction`."""
    wanted = None if splits is None else comma_list(splits)
    out, found = [], set()
    for rec in iter_records(corpus):  # an annotated queue may carry suggestions: they are ignored
        ins = rec.instruction
        if (wanted is not None and ins.split not in wanted) or (statuses is not None and ins.status not in statuses):
            continue
        if exclude_texts and identity_key(ins.text) in exclude_texts:
            if excluded is not None:
                excluded.append(ins.id)
            continue
        try:
            out.append(encode_instruction(ins, labels, ungrounded))
            found.add(ins.split)
            if no_layer is not None and ins.layer(labels.vocabulary) is None:
                no_layer.append(ins.id)
        except Skip as e:
            if skipped is not None:
                skipped.append(f"{rec.file}:{rec.line}: {ins.id}: {e}")
    if wanted is None:
        missing = [] if out else ["the corpus"]
    else:
        missing = [f"split {s!r}" for s in wanted if s not in found]
    if missing:
        which = missing[0] + (f" with status {', '.join(sorted(s.value for s in statuses))}" if statuses else "")
        raise InputError(f"no usable instructions of {which}", file=str(corpus),
                         fix="check the split names and statuses with `tage stats`, or set train.train_split / "
                             "train.dev_split / train.statuses")
    return out


@dataclass
class Batch:
    """Padded tensors of a list of examples. B examples, S sub-words, N words, T task steps, A argument steps."""

    input_ids: torch.Tensor  # (B, S)
    attention_mask: torch.Tensor  # (B, S)
    pool: torch.Tensor  # (B, N, S) word = pool @ sub-words ("first": one-hot rows, "mean": averaging rows)
    word_mask: torch.Tensor  # (B, N) bool, real words
    lengths: torch.Tensor  # (B,) words per example (kept on the CPU)
    tags: torch.Tensor  # (B, N) grounding tag ids
    tag_mask: torch.Tensor  # (B, N) bool: the words whose grounding tag is a target (real words of grounded examples)
    task_start: torch.Tensor  # (B, T)
    task_end: torch.Tensor  # (B, T)
    task_type: torch.Tensor  # (B, T)
    task_step: torch.Tensor  # (B, T) bool: a real step (a task or the final EOS)
    task_span: torch.Tensor  # (B, T) bool: a real task (the step has a span target)
    arg_start: torch.Tensor  # (B, T, A)
    arg_end: torch.Tensor  # (B, T, A)
    arg_type: torch.Tensor  # (B, T, A)
    arg_step: torch.Tensor  # (B, T, A) bool
    arg_span: torch.Tensor  # (B, T, A) bool
    task_bio: torch.Tensor  # (B, N) task spans as BIO tags (the baseline's targets): O, B-type, I-type
    arg_bio: torch.Tensor  # (B, N) argument spans as BIO tags (the baseline's targets)
    examples: list[Example] = field(default_factory=list)

    def to(self, device: torch.device | str) -> "Batch":
        moved = {k: (v.to(device) if isinstance(v, torch.Tensor) and k != "lengths" else v)
                 for k, v in self.__dict__.items()}
        return Batch(**moved)


def collate(examples: list[Example], tokenizer, pooling: str = "first", max_subwords: int = 256,
            pad_words: int = 0, pad_tasks: int = 0, pad_arguments: int = 0) -> Batch:
    """Pad a list of examples into a :class:`Batch` (``pad_*`` add extra padding, for tests)."""
    enc = tokenizer([e.tokens for e in examples], is_split_into_words=True, truncation=True,
                    max_length=max_subwords, padding=True, return_tensors="pt")
    B, S = enc["input_ids"].shape
    N = max(len(e.tokens) for e in examples) + pad_words
    T = max(len(e.tasks) for e in examples) + 1 + pad_tasks  # +1: the EOS task
    A = max([len(a) for e in examples for a in e.arguments] or [0]) + 1 + pad_arguments

    pool = torch.zeros(B, N, S)
    for b in range(B):
        seen: dict[int, list[int]] = {}
        for s, w in enumerate(enc.word_ids(b)):
            if w is not None:
                seen.setdefault(w, []).append(s)
        for w, subs in seen.items():
            if pooling == "first":
                pool[b, w, subs[0]] = 1.0
            else:
                pool[b, w, subs] = 1.0 / len(subs)

    lengths = torch.tensor([len(e.tokens) for e in examples])
    word_mask = torch.arange(N)[None, :] < lengths[:, None]
    tags = torch.zeros(B, N, dtype=torch.long)
    t_start, t_end, t_type = (torch.zeros(B, T, dtype=torch.long) for _ in range(3))
    t_step, t_span = torch.zeros(B, T, dtype=torch.bool), torch.zeros(B, T, dtype=torch.bool)
    a_start, a_end, a_type = (torch.zeros(B, T, A, dtype=torch.long) for _ in range(3))
    a_step, a_span = torch.zeros(B, T, A, dtype=torch.bool), torch.zeros(B, T, A, dtype=torch.bool)
    task_bio, arg_bio = torch.zeros(B, N, dtype=torch.long), torch.zeros(B, N, dtype=torch.long)
    for b, e in enumerate(examples):
        task_bio[b, : len(e.tokens)] = torch.tensor(bio_targets(len(e.tokens), e.tasks))
        arg_bio[b, : len(e.tokens)] = torch.tensor(bio_targets(len(e.tokens), [a for t in e.arguments for a in t]))
        tags[b, : len(e.tags)] = torch.tensor(e.tags, dtype=torch.long)
        for j, (s, en, ty) in enumerate(e.tasks):
            t_start[b, j], t_end[b, j], t_type[b, j] = s, en, ty
            t_span[b, j] = True
            for k, (as_, ae, aty) in enumerate(e.arguments[j]):
                a_start[b, j, k], a_end[b, j, k], a_type[b, j, k] = as_, ae, aty
                a_span[b, j, k] = True
            a_step[b, j, : len(e.arguments[j]) + 1] = True  # the arguments and their EOS (type 0)
        t_step[b, : len(e.tasks) + 1] = True  # the tasks and the EOS task (type 0)
    tag_mask = word_mask & torch.tensor([e.grounded for e in examples])[:, None]
    return Batch(enc["input_ids"], enc["attention_mask"], pool, word_mask, lengths, tags, tag_mask,
                 t_start, t_end, t_type, t_step, t_span, a_start, a_end, a_type, a_step, a_span,
                 task_bio, arg_bio, examples)


def bio_targets(n: int, spans: list[tuple[int, int, int]]) -> list[int]:
    """Spans (start, end, label >= 1) as BIO ids: O = 0, B-label = 2 label - 1, I-label = 2 label.

    A flat tag sequence cannot hold overlapping or shared spans: the first span over a word wins (this is
    the limitation of the sequence-labelling baseline that the nested decoders remove)."""
    tags = [0] * n
    for s, e, label in spans:
        if e < n and all(tags[i] == 0 for i in range(s, e + 1)):
            tags[s] = 2 * label - 1
            for i in range(s + 1, e + 1):
                tags[i] = 2 * label
    return tags


def example_from_text(text: str, id: str = "") -> Example:
    tokens = text.split()
    return Example(tokens, [], [], [0] * len(tokens), id)
