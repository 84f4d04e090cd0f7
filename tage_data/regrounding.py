"""Regenerating a grounding layer for a new detector vocabulary (``tage ground``).

The paper keeps grounding apart from the task layer so that a new object detector needs only a new
grounding layer. Given a vocabulary whose classes carry a ``lexicon`` (synonyms, plural forms, multi-word
names) and ``maps_from`` (classes of older vocabularies, written ``"tage-release@1:sofa"``), every argument
of every instruction is grounded from two kinds of evidence:

* the old layers: the argument's class under an old vocabulary, carried over through ``maps_from``;
* its words: the span's tokens, lemmatised with spaCy's English lookup lemmatiser, matched against the
  lexicon (each entry lemmatised the same way). The match nearest the end of the span wins (English noun
  phrases put the head last: "coffee table" is a table), the longer one on a tie.

They are combined without guessing: one class from each that agree, or one from either with nothing from
the other, grounds the argument; an old class that maps onto several new ones is narrowed by the words;
anything else is *ambiguous*. An argument that the old layer grounded but the new vocabulary cannot, or
(without any old layer) an object-like argument nothing matches, is *ungrounded*. Instructions with either
are marked ``needs_review`` and listed in the report, so an annotator works through exactly them.

The task layer is never touched, old layers are kept, and the new layer is rebuilt from scratch on every
run: running it twice gives the same corpus. With ``keep_existing`` an argument that the corpus already
grounds under the new vocabulary (an annotator's correction, say) keeps that label.
"""

from __future__ import annotations

import string
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from .errors import InputError
from .grounding import Chunk, chunks, grounding_of, tags_from_chunks
from .inventory import Vocabulary, installed_vocabularies, load_vocabulary
from .model import GroundingLayer, Instruction, Span, Status

# Argument types whose words name a thing a detector could see; without an old layer to say otherwise,
# one of these that matches nothing is reported as ungrounded.
OBJECT_ARGUMENTS = frozenset({"Theme", "Goal", "Source", "coGoal", "coSource", "Containing_object",
                              "Container_portal", "Device", "Cotheme", "Area"})
NOTE_PREFIX = "ground "


class Lemmatizer:
    """spaCy's English lookup lemmatiser on given words (no model download: spacy-lookups-data)."""

    def __init__(self) -> None:
        from .extras import require

        require("nlp", "tage ground (lemmatising argument words)")  # here, before any instruction is read
        self._cache: dict[str, str] = {}

    @cached_property
    def _pipe(self):
        import spacy

        nlp = spacy.blank("en")
        lemmatizer = nlp.add_pipe("lemmatizer", config={"mode": "lookup"})
        try:
            nlp.initialize()
        except (ValueError, OSError) as e:
            raise InputError(f"spaCy's lookup tables are missing ({e})",
                             fix="pip install 'tage[nlp]' (it brings spacy-lookups-data)") from None
        return nlp, lemmatizer

    def lemmas(self, words: Iterable[str]) -> list[str]:
        words = list(words)
        todo = [w for w in dict.fromkeys(words) if w not in self._cache]
        if todo:
            from spacy.tokens import Doc

            nlp, lemmatizer = self._pipe
            doc = lemmatizer(Doc(nlp.vocab, words=todo))
            for w, tok in zip(todo, doc):
                self._cache[w] = tok.lemma_.lower() or w
        return [self._cache[w] for w in words]


def normalise_word(token: str) -> str:
    """Lower case without surrounding punctuation ("Table." -> "table"); an all-punctuation token stays."""
    stripped = token.lower().strip(string.punctuation + "“”‘’")
    return stripped or token.lower()


@dataclass(frozen=True)
class _Entry:
    words: tuple[str, ...]
    lemmas: tuple[str, ...]
    cls: str


class Lexicon:
    """Every class's lexical references (and its own name, "alarm_clock" read as "alarm clock")."""

    def __init__(self, vocabulary: Vocabulary, lemmatizer: Lemmatizer):
        self.vocabulary = vocabulary
        self.lemmatizer = lemmatizer
        entries: dict[tuple[str, ...], set[str]] = {}
        for c in vocabulary.classes:
            for phrase in (c.name.replace("_", " "), *c.lexicon):
                words = tuple(normalise_word(w) for w in phrase.split())
                if words:
                    entries.setdefault(words, set()).add(c.name)
        self.entries = [_Entry(w, tuple(lemmatizer.lemmas(w)), cls) for w, classes in entries.items()
                        for cls in sorted(classes)]
        self.max_len = max((len(e.words) for e in self.entries), default=0)
        self._by_first: dict[str, list[_Entry]] = {}
        for e in self.entries:
            self._by_first.setdefault(e.words[0], []).append(e)
            self._by_first.setdefault(e.lemmas[0], []).append(e)

    def match(self, words: list[str], lemmas: list[str], start: int, end: int) -> tuple[set[str], Span | None]:
        """Classes of the best lexicon match inside tokens ``start..end``, and the matched tokens."""
        best: tuple[int, int] | None = None
        found: dict[tuple[int, int], set[str]] = {}
        for i in range(start, end + 1):
            for e in {id(x): x for x in self._by_first.get(words[i], []) + self._by_first.get(lemmas[i], [])}.values():
                j = i + len(e.words) - 1
                if j > end:
                    continue
                if all(words[i + k] == e.words[k] or lemmas[i + k] == e.lemmas[k] for k in range(len(e.words))):
                    found.setdefault((i, j), set()).add(e.cls)
                    key = (j, j - i)
                    if best is None or key > (best[1], best[1] - best[0]):
                        best = (i, j)
        if best is None:
            return set(), None
        return found[best], Span(start=best[0], end=best[1])


@dataclass(frozen=True)
class ClassMap:
    """``maps_from`` inverted: (old vocabulary key, old class) -> new classes."""

    targets: dict[tuple[str, str], frozenset[str]]

    @classmethod
    def of(cls, vocabulary: Vocabulary) -> "ClassMap":
        targets: dict[tuple[str, str], set[str]] = {}
        for c in vocabulary.classes:
            for ref in c.maps_from:
                vocab, sep, old = ref.rpartition(":")
                if not sep or not vocab or not old:
                    raise InputError(f"class {c.name}: maps_from entry {ref!r} is not 'vocabulary@version:class'",
                                     file=str(vocabulary.path) if vocabulary.path else None)
                key = load_vocabulary(vocab).key  # also checks that the old vocabulary exists
                targets.setdefault((key, old), set()).add(c.name)
        return cls({k: frozenset(v) for k, v in targets.items()})

    @property
    def vocabularies(self) -> frozenset[str]:
        return frozenset(k for k, _ in self.targets)


@dataclass
class ArgumentOutcome:
    task: int
    argument: int
    type: str
    phrase: str
    label: str  # the new class, or the unknown label
    how: str  # "map", "lexicon", "map+lexicon", "kept", "ambiguous", "ungrounded", "unk"
    old: dict[str, str] = field(default_factory=dict)  # old vocabulary -> old class
    candidates: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        d = {"task": self.task, "argument": self.argument, "type": self.type, "phrase": self.phrase,
             "label": self.label, "how": self.how}
        if self.old:
            d["old"] = self.old
        if self.candidates:
            d["candidates"] = list(self.candidates)
        return d


@dataclass
class InstructionOutcome:
    id: str
    arguments: list[ArgumentOutcome]
    conflicts: list[str]

    @property
    def problems(self) -> list[ArgumentOutcome]:
        return [a for a in self.arguments if a.how in ("ambiguous", "ungrounded")]

    @property
    def needs_review(self) -> bool:
        return bool(self.problems or self.conflicts)

    def as_dict(self) -> dict:
        return {"id": self.id,
                "ungrounded": [a.as_dict() for a in self.arguments if a.how == "ungrounded"],
                "ambiguous": [a.as_dict() for a in self.arguments if a.how == "ambiguous"],
                "conflicts": self.conflicts}


@dataclass
class GroundReport:
    vocabulary: str
    instructions: int = 0
    arguments: int = 0
    how: Counter = field(default_factory=Counter)  # how -> arguments
    old_grounded: int = 0  # arguments a class of an old layer grounded
    old_grounded_kept: int = 0  # ... of which the new layer grounds too
    needs_review: int = 0
    lost_classes: Counter = field(default_factory=Counter)  # "old@v:class" with no counterpart -> arguments
    unmatched_phrases: Counter = field(default_factory=Counter)  # phrase of an ungrounded argument -> n
    reviews: list[InstructionOutcome] = field(default_factory=list)
    installed: bool = True  # the vocabulary is found by name (so the validator can check the new layer)

    @property
    def grounded(self) -> int:
        return sum(self.how[k] for k in ("map", "lexicon", "map+lexicon", "kept"))

    @property
    def coverage_of_old(self) -> float:
        """Share of the arguments the old layers grounded that the new layer grounds too."""
        return self.old_grounded_kept / self.old_grounded if self.old_grounded else 0.0

    def summary(self) -> dict:
        return {"vocabulary": self.vocabulary, "instructions": self.instructions, "arguments": self.arguments,
                "grounded": self.grounded, "how": dict(self.how), "old_grounded": self.old_grounded,
                "old_grounded_kept": self.old_grounded_kept, "coverage_of_old": round(self.coverage_of_old, 4),
                "needs_review": self.needs_review, "lost_classes": dict(self.lost_classes.most_common()),
                "unmatched_phrases": dict(self.unmatched_phrases.most_common(50))}


class Regrounder:
    """Builds the layer of one vocabulary for instructions; keep one per run (it caches lemmas)."""

    def __init__(self, vocabulary: Vocabulary, object_arguments: frozenset[str] = OBJECT_ARGUMENTS,
                 keep_existing: bool = False):
        self.vocabulary = vocabulary  # checked when it was loaded (inventory.Vocabulary.from_file)
        self.keep_existing = keep_existing  # an existing label of this vocabulary wins (hand corrections)
        self.lemmatizer = Lemmatizer()
        self.lexicon = Lexicon(vocabulary, self.lemmatizer)
        self.class_map = ClassMap.of(vocabulary)
        self.object_arguments = object_arguments

    def _old_layers(self, ins: Instruction) -> list[GroundingLayer]:
        return [g for g in ins.grounding if g.vocabulary != self.vocabulary.key
                and g.vocabulary in self.class_map.vocabularies and len(g.tags) == len(ins.tokens)]

    def ground(self, ins: Instruction) -> tuple[Instruction, InstructionOutcome]:
        words = [normalise_word(t) for t in ins.tokens]
        lemmas = self.lemmatizer.lemmas(words)
        old_layers = self._old_layers(ins)
        existing = ins.layer(self.vocabulary.key) if self.keep_existing else None
        if existing is not None and (existing.vocabulary != self.vocabulary.key or len(existing.tags) != len(ins.tokens)):
            existing = None
        unknown = self.vocabulary.unknown
        outcomes: list[ArgumentOutcome] = []
        items: list[tuple[Span, str]] = []
        decided: dict[Span, ArgumentOutcome] = {}
        for ti, task in enumerate(ins.tasks):
            for ai, arg in enumerate(task.arguments):
                span = arg.span
                if span.end >= len(ins.tokens):
                    continue  # the validator reports it; nothing to ground
                if span in decided:  # a shared span (same object in two tasks): decided once
                    prev = decided[span]
                    outcomes.append(ArgumentOutcome(ti, ai, arg.type, prev.phrase, prev.label, prev.how,
                                                    prev.old, prev.candidates))
                    continue
                outcome, chunk = self._decide(ti, ai, arg.type, span, ins, words, lemmas, old_layers, unknown,
                                              existing)
                decided[span] = outcome
                outcomes.append(outcome)
                if chunk is not None:
                    items.append((chunk, outcome.label))
        tags, conflicts = tags_from_chunks(len(ins.tokens), items, unknown)
        conflict_notes = [f"{ins.phrase(s)} ({label}): {why}" for s, label, why in conflicts]
        result = InstructionOutcome(ins.id, outcomes, conflict_notes)
        layer = GroundingLayer(vocabulary=self.vocabulary.key, tags=tags)
        grounding = tuple(g for g in ins.grounding if g.vocabulary != self.vocabulary.key) + (layer,)
        notes = tuple(n for n in ins.notes if not n.startswith(f"{NOTE_PREFIX}{self.vocabulary.key}:"))
        update: dict = {"grounding": grounding, "notes": notes}
        if result.needs_review:
            if ins.tasks:
                update["status"] = Status.needs_review
            what = ", ".join(dict.fromkeys(f"{a.phrase!r} {a.how}" for a in result.problems)) or "; ".join(conflict_notes)
            update["notes"] = notes + (f"{NOTE_PREFIX}{self.vocabulary.key}: review {what}",)
        return ins.model_copy(update=update), result

    def _decide(self, ti: int, ai: int, arg_type: str, span: Span, ins: Instruction, words: list[str],
                lemmas: list[str], old_layers: list[GroundingLayer], unknown: str,
                existing: GroundingLayer | None = None) -> tuple[ArgumentOutcome, Span | None]:
        phrase = ins.phrase(span)
        if existing is not None:
            label = grounding_of(existing, span, unknown)
            if label != unknown and label in self.vocabulary:
                chunk = _chunk_inside(chunks(existing.tags), span, label)
                return ArgumentOutcome(ti, ai, arg_type, phrase, label, "kept"), chunk
        old: dict[str, str] = {}
        from_map: set[str] = set()
        old_chunk: Span | None = None
        for layer in old_layers:
            label = grounding_of(layer, span, unknown)
            if label == unknown:
                continue
            old[layer.vocabulary] = label
            from_map |= self.class_map.targets.get((layer.vocabulary, label), frozenset())
            old_chunk = old_chunk or _chunk_inside(chunks(layer.tags), span, label)
        from_words, matched = self.lexicon.match(words, lemmas, span.start, span.end)

        def done(label: str, how: str, chunk: Span | None, candidates: Iterable[str] = ()):
            return ArgumentOutcome(ti, ai, arg_type, phrase, label, how, old, tuple(sorted(candidates))), chunk

        if from_map and from_words:
            both = from_map & from_words
            if len(both) == 1:
                return done(next(iter(both)), "map+lexicon", matched)
            return done(unknown, "ambiguous", None, from_map | from_words)
        if from_map:
            if len(from_map) == 1:
                return done(next(iter(from_map)), "map", old_chunk or span)
            return done(unknown, "ambiguous", None, from_map)
        if from_words:
            if len(from_words) == 1:
                return done(next(iter(from_words)), "lexicon", matched)
            return done(unknown, "ambiguous", None, from_words)
        if old or (not old_layers and arg_type in self.object_arguments):
            return done(unknown, "ungrounded", None)
        return done(unknown, "unk", None)


def is_installed(vocab: Vocabulary) -> bool:
    """Whether ``vocab`` is found by its name@version (in schemas/vocabularies), as the validator looks it up. (A
    file that takes an installed name@version with other content is refused when it is loaded.)"""
    installed = installed_vocabularies().get(vocab.key)
    return installed is not None and installed.same_content(vocab)


def _chunk_inside(found: list[Chunk], span: Span, label: str) -> Span | None:
    inside = [c for c in found if c.label == label and span.start <= c.start and c.end <= span.end]
    return inside[-1].span if inside else None


def reground(instructions: Iterable[Instruction], vocabulary: str | Vocabulary,
             report: GroundReport | None = None, keep_existing: bool = False) -> Iterator[Instruction]:
    """Every instruction with its layer for ``vocabulary`` rebuilt; outcomes are added to ``report``."""
    vocab = vocabulary if isinstance(vocabulary, Vocabulary) else load_vocabulary(vocabulary)
    grounder = Regrounder(vocab, keep_existing=keep_existing)
    report = report if report is not None else GroundReport(vocab.key)
    report.vocabulary = vocab.key
    for ins in instructions:
        new, outcome = grounder.ground(ins)
        report.instructions += 1
        for a in outcome.arguments:
            report.arguments += 1
            report.how[a.how] += 1
            if a.old:
                report.old_grounded += 1
                if a.label != vocab.unknown:
                    report.old_grounded_kept += 1
                elif a.how == "ungrounded":
                    for v, c in a.old.items():
                        report.lost_classes[f"{v}:{c}"] += 1
            if a.how == "ungrounded":
                report.unmatched_phrases[a.phrase.lower()] += 1
        if outcome.needs_review:
            report.needs_review += 1
            report.reviews.append(outcome)
        yield new


def ground_corpus(corpus, vocabulary: str, out, keep_existing: bool = False, *,
                  allow_empty: bool = False) -> GroundReport:
    """Read a corpus, rebuild its ``vocabulary`` layer, write it to ``out`` with ``grounding-report.jsonl`` (in
    the same swap). The output guard refuses an ``out`` that is or holds ``corpus``, before any work."""
    import json

    from .corpus import CORPUS_OUTPUT, iter_instructions, load_manifest_or_none, write_corpus
    from .output_guard import check_output

    corpus, out = Path(corpus), Path(out)
    vocab = load_vocabulary(vocabulary)
    check_output(out, CORPUS_OUTPUT, [corpus])  # before the work: write_corpus checks again
    manifest = load_manifest_or_none(corpus)
    fields = {}
    if manifest is not None:
        fields = {k: getattr(manifest, k) for k in ("description", "license", "citation", "homepage", "version")
                  if getattr(manifest, k)}
    name = manifest.name if manifest is not None else corpus.stem
    report = GroundReport(vocab.key)
    report.installed = is_installed(vocab)

    def report_file() -> dict[str, str]:  # asked for once every instruction is written: the report is complete
        lines = [{"summary": report.summary()}, *(r.as_dict() for r in report.reviews)]
        return {"grounding-report.jsonl": "".join(json.dumps(x, ensure_ascii=False) + "\n" for x in lines)}

    write_corpus(out, reground(iter_instructions(corpus), vocab, report, keep_existing), name=name,
                 inputs=[corpus], allow_empty=allow_empty, extra_files=report_file, **fields)
    return report
