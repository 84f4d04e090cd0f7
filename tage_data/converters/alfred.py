"""ALFRED's crowd language -> an annotation queue of unannotated tagE instructions.

ALFRED (Shridhar et al., CVPR 2020) keeps its language in ``traj_data.json`` under
``turk_annotations.anns[]``: one ``task_desc`` (the goal) and a list of ``high_descs`` (the steps) per
annotation. This module reads those files (one file, a split folder, or the whole ``json_2.1.0`` tree; the
test splits have no task folder and no plan) or the one-trial-per-line ``annotations.jsonl`` extract, and
turns every sentence into an :class:`Instruction` with status ``todo``:

* tokens come from spaCy's English tokenizer (``spacy.blank("en")``, no model), so the annotator labels
  the tokens a spaCy pipeline will see; ``text`` is those tokens joined by single spaces (the data model's
  rule), and the crowd's raw sentence stays in ``provenance.extra["raw"]``;
* sentences that are identical after normalisation (see :data:`NORMALISATIONS`) are folded, within a split,
  into the first occurrence, which records ``count`` and the ids of the others (``duplicates``);
* a selection (splits, task types, fields, and a seeded sample balanced across task types) makes a queue
  of a size an annotator can work through.

Two streaming passes over the input keep memory flat in the size of the corpus: the first only counts
(a 16-byte digest per distinct sentence), the second tokenises the chosen sentences in batches and writes
them. Each distinct sentence is tokenised once, and spaCy runs once per distinct space-separated chunk
(:class:`ChunkCachedTokenizer`).
"""

from __future__ import annotations

import hashlib
import json
import random
import re
import unicodedata
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..corpus import iter_lines
from ..errors import InputError
from ..input_files import MiB, check_path, regular_file
from ..extras import require
from ..jsonfile import load_json
from ..model import Instruction, Provenance, Status
from ..text import identity_key
from .base import Converter, CorpusInfo, import_corpus

CORPUS = "alfred"
MAX_TRAJ_BYTES = 64 * MiB  # a traj_data.json holds one trial's plan and language: a few MB at most
SPLITS = ("train", "valid_seen", "valid_unseen", "tests_seen", "tests_unseen")
FIELDS = ("task_desc", "high_descs")
NO_TASK_TYPE = "none"  # the balancing group of trials without a task type (the test splits)
BATCH = 2000  # sentences per tokenizer batch

#: ``none``: fold only byte-identical sentences; ``space`` (default): trim and collapse whitespace first;
#: ``punct``: also drop trailing sentence punctuation (``.``, ``!``, ``?``, ``,``, ``;``, ``:``), as in the
#: tagE release, whose inputs have no final period; ``identity``: fold what ``tage validate`` and ``tage split``
#: call the same input (:func:`tage_data.text.identity_key`: case, punctuation, hyphens), tokenising the
#: first occurrence as ``space`` does. Whitespace never reaches the tokens in any mode.
NORMALISATIONS = ("none", "space", "punct", "identity")
_TRAILING_PUNCT = re.compile(r"[\s.!?,;:]+$")

DESCRIPTION = ("ALFRED 2.1.0 crowd instructions (task_desc and high_descs) as an unannotated tagE queue, "
               "tokenized with spaCy's English tokenizer.")
CITATION = ("Shridhar, Thomason, Gordon, Bisk, Han, Mottaghi, Zettlemoyer, Fox. ALFRED: A Benchmark for "
            "Interpreting Grounded Instructions for Everyday Tasks. CVPR 2020.")
HOMEPAGE = "https://github.com/askforalfred/alfred"
LICENSE = "MIT"  # ALFRED has no recipe in corpora/recipes: until it has one, the manifest says what is declared here


@dataclass(frozen=True)
class Trial:
    """One trial's language and where it came from."""

    split: str | None
    task: str | None  # the task folder (None in the test splits)
    trial: str
    task_type: str | None
    file: str  # as recorded in provenance: relative to the folder above the split, else the file name
    line: int | None  # 1-based line in annotations.jsonl; None for traj_data.json
    anns: tuple[dict, ...]
    floor_plan: str | None = None
    scene_num: int | None = None
    pddl_params: dict | None = None

    @property
    def group(self) -> str:
        return self.task_type or NO_TASK_TYPE


@dataclass(frozen=True)
class Sentence:
    trial: Trial
    annotation: int
    field: str  # "task_desc" or "high_descs"
    step: int | None  # index into high_descs
    raw: str

    @property
    def id(self) -> str:
        t = self.trial
        head = f"{CORPUS}/{t.split}/{t.trial}" if t.split else f"{CORPUS}/{t.trial}"
        tail = self.field if self.step is None else f"{self.field}/{self.step}"
        return f"{head}/{self.annotation}/{tail}"


@dataclass(frozen=True)
class Selection:
    """Which sentences go into the queue. Empty sets mean "all"."""

    splits: frozenset[str] = frozenset()
    task_types: frozenset[str] = frozenset()
    fields: frozenset[str] = frozenset(FIELDS)
    sample: int | None = None  # distinct sentences, balanced across task types
    seed: int = 0

    def keeps(self, trial: Trial) -> bool:
        return (not self.splits or trial.split in self.splits) and (
            not self.task_types or trial.group in self.task_types)


@dataclass
class ImportReport:
    trials: int = 0
    annotations: int = 0
    sentences: int = 0  # every sentence read
    selected_by_filter: int = 0  # sentences passing split / task type / field filters
    empty: int = 0  # empty after normalisation (not written)
    distinct: int = 0  # after folding duplicates
    written: int = 0
    by_split: Counter = field(default_factory=Counter)  # written, per split
    by_task_type: Counter = field(default_factory=Counter)  # written, per task type ("none" for test splits)
    available_task_types: Counter = field(default_factory=Counter)  # trials per task type in the input
    available_splits: Counter = field(default_factory=Counter)  # trials per split in the input

    @property
    def folded(self) -> int:
        return self.selected_by_filter - self.empty - self.distinct


# --- normalising --------------------------------------------------------------------------------------------

def normalise(raw: str, mode: str = "space") -> str:
    """The sentence as it is tokenised (whitespace collapsed) and, in every mode but ``identity``, compared
    for folding."""
    if mode == "none":
        return raw
    text = " ".join(raw.split())
    if mode == "punct":
        text = _TRAILING_PUNCT.sub("", text)
    return text


def _printable(text: str) -> str:
    """The text without control characters other than whitespace (an escape a crowd worker's browser let through
    is no word, and `tage validate` reports it as TG604); the raw sentence keeps them, in provenance."""
    return text if text.isprintable() else "".join(c for c in text if c.isspace() or unicodedata.category(c) != "Cc")


def _check_mode(mode: str) -> None:
    if mode not in NORMALISATIONS:
        raise InputError(f"unknown normalisation {mode!r}", fix=f"use one of {', '.join(NORMALISATIONS)}")


# --- reading ------------------------------------------------------------------------------------------------

def _check_anns(anns: Any, file: str, line: int | None, where: str) -> tuple[dict, ...]:
    """The annotations of one trial, each with a task_desc string and a list of high_descs strings."""
    def bad(what: str) -> InputError:
        return InputError(f"{where}{what}", file=file, line=line,
                          fix="each annotation needs \"task_desc\": a string and \"high_descs\": a list of strings")

    if not isinstance(anns, list):
        raise bad(" is not a list")
    for i, ann in enumerate(anns):
        if not isinstance(ann, dict):
            raise bad(f"[{i}] is not an object")
        if not isinstance(ann.get("task_desc"), str):
            raise bad(f"[{i}].task_desc is missing or not a string")
        descs = ann.get("high_descs")
        if not isinstance(descs, list) or not all(isinstance(d, str) for d in descs):
            raise bad(f"[{i}].high_descs is missing or not a list of strings")
    return tuple(anns)


def _layout(path: Path) -> tuple[str | None, str | None, str]:
    """(split, task folder, provenance file name) from ``<split>/<task>/<trial>/traj_data.json`` or
    ``<split>/<trial>/traj_data.json`` (test splits)."""
    trial_dir = path.absolute().parent
    if trial_dir.parent.name in SPLITS:
        return trial_dir.parent.name, None, path.absolute().relative_to(trial_dir.parent.parent).as_posix()
    if trial_dir.parent.parent.name in SPLITS:
        base = trial_dir.parent.parent.parent
        return trial_dir.parent.parent.name, trial_dir.parent.name, path.absolute().relative_to(base).as_posix()
    return None, None, path.name


def read_traj_file(path: Path) -> Trial:
    """The language of one ``traj_data.json`` (read whole: at most :data:`MAX_TRAJ_BYTES`)."""
    path = Path(path)
    regular_file(path, "traj_data.json", max_bytes=MAX_TRAJ_BYTES)
    try:
        data = load_json(path, what="traj_data.json")
    except InputError as e:
        e.fix = e.fix or "re-extract this traj_data.json from the ALFRED release"
        raise
    if not isinstance(data, dict) or not isinstance(data.get("turk_annotations"), dict):
        raise InputError("no turk_annotations object: not an ALFRED traj_data.json", file=str(path),
                         fix="pass traj_data.json files from ALFRED's json_2.1.0 release, or annotations.jsonl")
    split, task, label = _layout(path)
    anns = _check_anns(data["turk_annotations"].get("anns"), str(path), None, "turk_annotations.anns")
    scene = data.get("scene") if isinstance(data.get("scene"), dict) else {}
    trial = data.get("task_id") if isinstance(data.get("task_id"), str) else path.parent.name
    return Trial(split=split, task=task, trial=trial, task_type=_str_or_none(data.get("task_type")),
                 file=label, line=None, anns=anns, floor_plan=_str_or_none(scene.get("floor_plan")),
                 scene_num=scene.get("scene_num") if isinstance(scene.get("scene_num"), int) else None,
                 pddl_params=data.get("pddl_params") if isinstance(data.get("pddl_params"), dict) else None)


def _str_or_none(value: Any) -> str | None:
    return value if isinstance(value, str) and value else None


def read_annotations_jsonl(path: Path) -> Iterator[Trial]:
    """Stream the trials of ``annotations.jsonl`` (one trial per line; layout in corpora/alfred/SOURCE.md)."""
    path = Path(path)
    for lineno, line in iter_lines(path):
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            why = e.msg if isinstance(e, json.JSONDecodeError) else "not UTF-8"
            raise InputError(f"invalid JSON: {why}", file=str(path), line=lineno,
                             fix="each line must be one JSON object describing a trial") from None
        if not isinstance(rec, dict):
            raise InputError("line is not a JSON object", file=str(path), line=lineno)
        for key in ("split", "trial"):
            if not isinstance(rec.get(key), str) or not rec[key]:
                raise InputError(f"{key!r} is missing or not a string", file=str(path), line=lineno,
                                 fix="every line needs split, trial and anns (see SOURCE.md)")
        anns = _check_anns(rec.get("anns"), str(path), lineno, "anns")
        scene = rec.get("scene") if isinstance(rec.get("scene"), dict) else {}
        yield Trial(split=rec["split"], task=_str_or_none(rec.get("task")), trial=rec["trial"],
                    task_type=_str_or_none(rec.get("task_type")), file=path.name, line=lineno, anns=anns,
                    floor_plan=_str_or_none(scene.get("floor_plan")),
                    scene_num=scene.get("scene_num") if isinstance(scene.get("scene_num"), int) else None,
                    pddl_params=rec.get("pddl_params") if isinstance(rec.get("pddl_params"), dict) else None)


def iter_trials(path: Path | str) -> Iterator[Trial]:
    """Every trial under ``path``: a traj_data.json, a folder of them (any depth), or annotations.jsonl."""
    path = check_path(path, fix="pass a traj_data.json file, a split folder, the json_2.1.0 folder, or annotations.jsonl")
    if not path.is_dir():
        if path.suffix == ".jsonl":
            yield from read_annotations_jsonl(path)
        else:
            yield read_traj_file(path)
        return
    files = sorted(path.rglob("traj_data.json"))
    if files and (path / "annotations.jsonl").exists():
        raise InputError("this folder holds both annotations.jsonl and traj_data.json files", file=str(path),
                         fix="pass one of them: the annotations.jsonl file, or the json_2.1.0 folder")
    if not files:
        raise InputError("no traj_data.json under this folder", file=str(path),
                         fix="pass a traj_data.json file, a split folder, the json_2.1.0 folder, or annotations.jsonl")
    for f in files:
        yield read_traj_file(f)


def sentences(trial: Trial, fields: Iterable[str] = FIELDS) -> Iterator[Sentence]:
    """The trial's sentences in reading order: per annotation, its task_desc, then its high_descs."""
    fields = frozenset(fields)
    for i, ann in enumerate(trial.anns):
        if "task_desc" in fields:
            yield Sentence(trial, i, "task_desc", None, ann["task_desc"])
        if "high_descs" in fields:
            for j, raw in enumerate(ann["high_descs"]):
                yield Sentence(trial, i, "high_descs", j, raw)


# --- selecting ----------------------------------------------------------------------------------------------

def _key(split: str | None, text: str) -> bytes:
    return hashlib.blake2b(f"{split}\0{text}".encode(), digest_size=16).digest()


def _compared(s: Sentence, mode: str, fold: bool) -> tuple[str, bytes] | None:
    """The sentence's text to tokenise and its folding key; None when nothing is left of it after normalising."""
    folded = normalise(s.raw, mode)
    text = _printable(folded)
    same = identity_key(s.raw) if mode == "identity" else folded
    if not text.split() or not same:
        return None
    return text, (_key(s.trial.split, same) if fold else _key(None, s.id))


def balanced_quotas(sizes: dict[str, int], n: int) -> dict[str, int]:
    """Split ``n`` across groups as evenly as their sizes allow; a small group's unused share goes to the
    others. Left-over single items go to groups in name order, so the result is deterministic."""
    quotas = {g: 0 for g in sizes}
    left = min(n, sum(sizes.values()))
    open_groups = sorted(g for g, s in sizes.items() if s > 0)
    while left > 0 and open_groups:
        each = max(1, left // len(open_groups))
        for g in list(open_groups):
            if left == 0:
                break
            take = min(each, sizes[g] - quotas[g], left)
            quotas[g] += take
            left -= take
            if quotas[g] == sizes[g]:
                open_groups.remove(g)
    return quotas


@dataclass
class _Pool:
    """Pass one's result: per distinct sentence its count and folded ids; the groups for sampling."""

    counts: dict[bytes, int] = field(default_factory=dict)
    duplicates: dict[bytes, list[str]] = field(default_factory=dict)
    groups: dict[str, list[bytes]] = field(default_factory=dict)


def _survey(path: Path, selection: Selection, mode: str, fold: bool, report: ImportReport) -> _Pool:
    pool = _Pool()
    seen_trials: dict[tuple[str | None, str], str] = {}
    for trial in iter_trials(path):
        where = f"{trial.file}:{trial.line}" if trial.line else trial.file
        ident = (trial.split, trial.trial)
        if ident in seen_trials:
            raise InputError(f"trial {trial.trial} of split {trial.split} appears twice (also in {seen_trials[ident]})",
                             file=where, fix="remove the copy: ids are built from split and trial")
        seen_trials[ident] = where
        report.trials += 1
        report.annotations += len(trial.anns)
        report.available_splits[str(trial.split)] += 1
        report.available_task_types[trial.group] += 1
        report.sentences += sum(1 + len(a["high_descs"]) for a in trial.anns)
        if not selection.keeps(trial):
            continue
        for s in sentences(trial, selection.fields):
            report.selected_by_filter += 1
            compared = _compared(s, mode, fold)
            if compared is None:
                report.empty += 1
                continue
            _, key = compared
            n = pool.counts.get(key)
            if n is None:
                pool.counts[key] = 1
                pool.groups.setdefault(trial.group, []).append(key)
            else:
                pool.counts[key] = n + 1
                pool.duplicates.setdefault(key, []).append(s.id)
    report.distinct = len(pool.counts)
    _check_selection(selection, report)
    return pool


def _check_selection(selection: Selection, report: ImportReport) -> None:
    unknown_splits = sorted(selection.splits - set(report.available_splits))
    if unknown_splits:
        raise InputError(f"no trial of split {', '.join(unknown_splits)} in the input",
                         fix=f"splits present: {', '.join(sorted(report.available_splits))}")
    unknown_types = sorted(selection.task_types - set(report.available_task_types))
    if unknown_types:
        raise InputError(f"no trial of task type {', '.join(unknown_types)} in the input",
                         fix=f"task types present: {', '.join(sorted(report.available_task_types))}")
    if report.distinct == 0:
        raise InputError("no sentence matches the selection", fix="widen --split, --task-type or --field")


def _sample(pool: _Pool, selection: Selection) -> set[bytes] | None:
    if selection.sample is None:
        return None
    sizes = {g: len(keys) for g, keys in pool.groups.items()}
    quotas = balanced_quotas(sizes, selection.sample)
    rng = random.Random(selection.seed)
    chosen: set[bytes] = set()
    for g in sorted(pool.groups):
        chosen.update(rng.sample(pool.groups[g], quotas[g]))
    return chosen


# --- tokenising and writing ---------------------------------------------------------------------------------

def english_tokenizer():
    """spaCy's rule-based English tokenizer (no statistical model, nothing downloaded)."""
    require("nlp", "tage import alfred (spaCy's English tokenizer)")
    import spacy

    return spacy.blank("en").tokenizer


class ChunkCachedTokenizer:
    """spaCy's tokenizer, applied once per distinct space-separated chunk.

    spaCy's tokenizer splits on spaces first and tokenises each chunk on its own (prefixes, suffixes,
    infixes, exceptions), so a sentence's tokens are the concatenation of its chunks' tokens, unless a
    tokenizer exception itself contains a space: then this class tokenises whole sentences instead. ALFRED
    has about 4,400 distinct chunks in 198,000 sentences, so the cache turns most tokenizer calls into
    lookups. Uncached chunks go through ``tokenizer.pipe`` in batches. The cache is cleared when it reaches
    ``max_entries``, which bounds memory on any input.
    """

    def __init__(self, tokenizer=None, max_entries: int = 200_000):
        self.tokenizer = tokenizer or english_tokenizer()
        self.max_entries = max_entries
        self.cache: dict[str, tuple[str, ...]] = {}
        rules = getattr(self.tokenizer, "rules", None) or {}
        self.by_chunk = not any(" " in k and k != " " for k in rules)
        # A chunk in which a tokenizer exception matched inside it (":)" in "0:)") can tokenise differently
        # in context (spaCy re-matches exceptions over the whole text): sentences holding one are tokenised
        # whole. Found by a property test; in ALFRED 72 chunks ("cabinet's": "'s" is an exception) put 1,820
        # of 152,513 distinct sentences on the slow path.
        self.exceptions = frozenset(rules)
        self.unsafe: set[str] = set()

    def tokenize_many(self, texts: list[str]) -> list[list[str]]:
        """Tokens of each text (whitespace already collapsed to single spaces)."""
        if not self.by_chunk:
            return [tokens_of(doc) for doc in self.tokenizer.pipe(texts, batch_size=BATCH)]
        if len(self.cache) > self.max_entries:
            self.cache.clear()
        todo = list(dict.fromkeys(c for t in texts for c in t.split(" ") if c and c not in self.cache))
        for chunk, doc in zip(todo, self.tokenizer.pipe(todo, batch_size=BATCH)):
            toks = tuple(tokens_of(doc))
            self.cache[chunk] = toks
            if len(toks) > 1 and any(tok in self.exceptions for tok in toks):
                self.unsafe.add(chunk)
        out: list[list[str] | None] = []
        whole: list[int] = []
        for t in texts:
            chunks = [c for c in t.split(" ") if c]
            if self.unsafe and any(c in self.unsafe for c in chunks):
                whole.append(len(out))
                out.append(None)
                continue
            toks: list[str] = []
            for c in chunks:
                toks += self.cache[c]
            out.append(toks)
        for i, doc in zip(whole, self.tokenizer.pipe([texts[i] for i in whole], batch_size=BATCH)):
            out[i] = tokens_of(doc)
        return out


def tokens_of(doc) -> list[str]:
    """Non-space tokens; a token holding whitespace (not produced after normalising, but the data model
    forbids it) is split on it."""
    out: list[str] = []
    for tok in doc:
        if not tok.is_space:
            out += tok.text.split()
    return out


def _instruction(s: Sentence, tokens: list[str], count: int, duplicates: list[str] | None) -> Instruction:
    t = s.trial
    extra: dict[str, Any] = {"split": t.split, "task": t.task, "trial": t.trial, "task_type": t.task_type,
                             "annotation": s.annotation, "field": s.field, "step": s.step, "raw": s.raw,
                             "count": count}
    if duplicates:
        extra["duplicates"] = duplicates
    if t.floor_plan is not None:
        extra["floor_plan"] = t.floor_plan
    if t.scene_num is not None:
        extra["scene_num"] = t.scene_num
    if t.pddl_params is not None:
        extra["pddl_params"] = t.pddl_params
    return Instruction(id=s.id, text=" ".join(tokens), tokens=tuple(tokens), split=t.split, status=Status.todo,
                       provenance=Provenance(corpus=CORPUS, original_id=t.trial, file=t.file, row=t.line,
                                             extra=extra))


def iter_alfred(path: Path | str, selection: Selection = Selection(), *, mode: str = "space", fold: bool = True,
                report: ImportReport | None = None, tokenizer: ChunkCachedTokenizer | None = None) -> Iterator[Instruction]:
    """Stream the queue's instructions in input order (first occurrence of each folded sentence)."""
    _check_mode(mode)
    bad_fields = selection.fields - set(FIELDS)
    if bad_fields or not selection.fields:
        raise InputError(f"unknown field {', '.join(sorted(bad_fields)) or '(none given)'}",
                         fix=f"use {' and/or '.join(FIELDS)}")
    if selection.sample is not None and selection.sample < 1:
        raise InputError(f"sample size must be at least 1, not {selection.sample}")
    path = Path(path)
    report = report if report is not None else ImportReport()
    tokenizer = tokenizer or ChunkCachedTokenizer()  # before the first pass: a missing spaCy is said at once
    pool = _survey(path, selection, mode, fold, report)
    chosen = _sample(pool, selection)
    emitted: set[bytes] = set()
    batch: list[tuple[Sentence, bytes, str]] = []

    def flush() -> Iterator[Instruction]:
        token_lists = tokenizer.tokenize_many([" ".join(text.split()) for _, _, text in batch])
        for (s, key, _), tokens in zip(batch, token_lists):
            ins = _instruction(s, tokens, pool.counts[key], pool.duplicates.get(key))
            report.written += 1
            report.by_split[str(ins.split)] += 1
            report.by_task_type[s.trial.group] += 1
            yield ins
        batch.clear()

    for trial in iter_trials(path):
        if not selection.keeps(trial):
            continue
        for s in sentences(trial, selection.fields):
            compared = _compared(s, mode, fold)
            if compared is None:
                continue
            text, key = compared
            if key in emitted or (chosen is not None and key not in chosen):
                continue
            emitted.add(key)
            batch.append((s, key, text))
            if len(batch) >= BATCH:
                yield from flush()
    if batch:
        yield from flush()


class AlfredConverter(Converter[ImportReport]):
    """ALFRED's crowd sentences (see the module docstring) as an annotation queue. Needs the ``nlp`` extra."""

    def __init__(self, path: Path | str, selection: Selection = Selection(), *, mode: str = "space",
                 fold: bool = True, name: str = CORPUS):
        self.path, self.selection, self.mode, self.fold = Path(path), selection, mode, fold
        self.info = CorpusInfo.declared(name, description=DESCRIPTION, license=LICENSE, homepage=HOMEPAGE,
                                        citation=CITATION)
        self.report = ImportReport()

    def inputs(self) -> tuple[Path, ...]:
        return (self.path,)

    def instructions(self) -> Iterator[Instruction]:
        return iter_alfred(self.path, self.selection, mode=self.mode, fold=self.fold, report=self.report)


def import_alfred(path: Path | str, out: Path | str, selection: Selection = Selection(), *, mode: str = "space",
                  fold: bool = True, name: str = CORPUS, allow_empty: bool = False) -> ImportReport:
    """Write the queue as a canonical corpus folder at ``out`` (atomically: a failure leaves ``out`` as it was)."""
    return import_corpus(AlfredConverter(path, selection, mode=mode, fold=fold, name=name), out,
                         allow_empty=allow_empty)
