"""HuRIC 2.1 -> tagE.

Each ``.hrc`` file holds one command. Its frames become tagE tasks and its frame elements arguments,
through the mapping in ``schemas/mappings/huric.json`` (data, not code). Arguments are either HuRIC's whole
constituents (``spans="huric"``) or trimmed to the tagE convention (``spans="tage"``): the noun phrase
around the semantic head without determiner, with a spatial word such as "left" in "to the left of the tv"
kept as a modifier. The semantic map and the gold lexical groundings give a grounding layer, with the
entity types mapped onto a detector vocabulary by a mapping file, or kept as their own vocabulary.

The HuRIC side of every instruction (file, example id, subset, language, the original frames with 0-based
token indices, the semantic map and the groundings) is kept in ``provenance.extra``: a downstream grounder
needs the map, and an auditor the original annotation.

A file that is unsafe or broken is reported by name and line; the rest of the corpus still converts.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..grounding import tags_from_chunks
from ..inventory import DEFAULT_VOCABULARY, load_vocabulary
from ..jsonfile import load_json
from ..resources import schemas_dir
from ..model import Argument, GroundingLayer, Instruction, Modifier, Provenance, Span, Status, Task
from .base import Converter, CorpusInfo, import_corpus
from .huric_readme import ReadmeTables, read_readme_tables
from .huric_xml import Frame, FrameElement, HuricExample, HuricFileError, Token, read_hrc

CORPUS = "huric"  # the name of its recipe in corpora/recipes, so `tage stats` finds the reference
REPORT = "huric-report.json"
VERSION = "2.1"
OWN_VOCABULARY = "huric-types"
SPAN_MODES = ("tage", "huric")
DEFAULT_LANGUAGE = "en"


# ----------------------------------------------------------------------------------------------- mapping

@dataclass(frozen=True)
class ElementRule:
    """Where one HuRIC frame element goes: ``type`` normally, ``room`` when its head is a room,
    ``if_present[X]`` when the frame also has an element named X. ``None`` everywhere: no tagE slot.
    ``room_also`` is a second argument on the same span when the head is a room: tagE annotates "go to the
    kitchen" with both a Goal and an Area on "kitchen". ``inside`` is the type when the element starts with
    a containment preposition and its head is no room; ``inside_also`` is a second argument there instead
    (tagE gives "put the can *in the bin*" a Goal and a Containing_object on "bin")."""

    type: str | None
    room: str | None = None
    if_present: tuple[tuple[str, str], ...] = ()
    room_also: str | None = None
    inside: str | None = None
    inside_also: str | None = None

    @classmethod
    def parse(cls, value: Any, where: str) -> "ElementRule":
        if value is None or isinstance(value, str):
            return cls(value)
        if isinstance(value, dict) and "type" in value:
            return cls(value["type"], value.get("room"), tuple((value.get("if_present") or {}).items()),
                       value.get("room_also"), value.get("inside"), value.get("inside_also"))
        raise InputError(f"{where}: an element rule is null, a type name, or {{'type': ..., 'room': ..., "
                         f"'if_present': {{...}}}}, not {value!r}")


@dataclass(frozen=True)
class FrameRule:
    task: str | None
    elements: dict[str, ElementRule]
    when_element: tuple[tuple[str, "FrameRule"], ...] = ()
    approximate: bool = False
    when_lemma: tuple[tuple[str, "FrameRule"], ...] = ()


@dataclass(frozen=True)
class NestedRules:
    """Arguments tagE reads inside one HuRIC element, after its head ("the plate *in the kitchen*").

    ``roles[T]`` lists the types of the first, second, ... prepositional phrase after an argument of type T
    (a Theme's are its Source, then a coSource); a phrase whose head is a room is also ``room``; a phrase
    after one of the language's ``attribute_prepositions`` ("the man *with* the green scarf") gives an argument
    of type ``attribute`` for each of its conjuncts. The phrase of a type in ``partitive`` runs on through "of" ("a bottle
    *of wine*"), and that of a type in ``whole`` to the end of its element ("follow the person *in front of
    you*"), short of an attribute preposition. A task of a type in ``relative`` anchored just after a relative
    pronoun ("the radio *that is* on the shelf") is folded into the task of the pronoun's antecedent: its place
    arguments become the antecedent's nested ones. Empty: none of this (the converter before these rules)."""

    roles: dict[str, tuple[str, ...]] = field(default_factory=dict)
    room: str | None = None
    attribute: str | None = None
    partitive: frozenset[str] = frozenset()
    whole: frozenset[str] = frozenset()
    relative: frozenset[str] = frozenset()  # task types that are no task after a relative pronoun (`fold_relative`)


@dataclass(frozen=True)
class LanguageRules:
    rooms: frozenset[str]
    spatial_words: dict[str, str]
    attribute_words: dict[str, str]
    pronouns: frozenset[str]
    noun: frozenset[str]
    nominal_modifier: frozenset[str]
    determiner: frozenset[str]
    articles: frozenset[str]
    containment: frozenset[str]
    preposition: frozenset[str]
    pronoun_pos: frozenset[str]
    head_final: bool
    expletive: frozenset[str] = frozenset()  # POS of "there" in "there is": not part of the task phrase
    conjunction: frozenset[str] = frozenset()
    attribute_prepositions: frozenset[str] = frozenset()
    partitive: frozenset[str] = frozenset()  # "of" in "a bottle of wine": an object's phrase runs on through it
    relative_pronouns: frozenset[str] = frozenset()


@dataclass(frozen=True)
class HuricMapping:
    frames: dict[str, FrameRule]
    elements: dict[str, ElementRule]
    languages: dict[str, LanguageRules]
    path: Path | None = None
    nested: NestedRules = NestedRules()

    def rule_for(self, frame: Frame, lemmas: frozenset[str] = frozenset()) -> tuple[FrameRule | None, str | None]:
        """The frame's rule and the tagE task type, or (None, None). A ``when_element`` variant applies when
        the frame has that element, else a ``when_lemma`` one when its lexical unit has that lemma."""
        rule = self.frames.get(frame.name)
        if rule is None:
            return None, None
        names = {e.name for e in frame.elements}
        variants = [v for el, v in rule.when_element if el in names] + [v for lm, v in rule.when_lemma if lm in lemmas]
        if variants:
            variant = variants[0]
            merged = {**rule.elements, **variant.elements}
            return FrameRule(variant.task, merged, (), rule.approximate), variant.task
        return rule, rule.task

    def _element_rule(self, frame_rule: FrameRule | None, element: str) -> ElementRule | None:
        return (frame_rule.elements.get(element) if frame_rule else None) or self.elements.get(element)

    def also_types(self, frame_rule: FrameRule | None, element: str, is_room: bool,
                   inside: bool = False) -> tuple[str, ...]:
        """Extra argument types on the same span: ``room_also`` when the head is a room, ``inside_also`` when
        the element starts with a containment preposition and its head is no room."""
        rule = self._element_rule(frame_rule, element)
        if rule is None:
            return ()
        if is_room:
            return (rule.room_also,) if rule.room_also else ()
        return (rule.inside_also,) if inside and rule.inside_also else ()

    def element_type(self, frame_rule: FrameRule | None, element: str, frame_elements: set[str],
                     is_room: bool, inside: bool = False) -> str | None:
        rule = self._element_rule(frame_rule, element)
        if rule is None:
            return None
        if inside and not is_room and rule.inside:
            return rule.inside
        for other, target in rule.if_present:
            if other in frame_elements:
                return target
        if is_room and rule.room:
            return rule.room
        return rule.type

    def language(self, lang: str) -> LanguageRules:
        if lang not in self.languages:
            known = ", ".join(sorted(self.languages))
            raise InputError(f"the HuRIC mapping has no rules for language {lang!r}", file=str(self.path),
                             fix=f"add {lang!r} to 'pos', 'rooms', 'spatial_words' and 'pronouns' (known: {known})")
        return self.languages[lang]


def load_mapping(path: Path | None = None) -> HuricMapping:
    path = Path(path) if path else schemas_dir() / "mappings" / "huric.json"
    data = load_json(path, what="mapping file")
    try:
        def frame_rule(name: str, spec: dict) -> FrameRule:
            elements = {k: ElementRule.parse(v, f"{path}: frame {name}, element {k}")
                        for k, v in (spec.get("elements") or {}).items()}
            variants = tuple((el, frame_rule(f"{name}/{el}", v)) for el, v in (spec.get("when_element") or {}).items())
            by_lemma = tuple((lm.lower(), frame_rule(f"{name}/{lm}", v))
                             for lm, v in (spec.get("when_lemma") or {}).items())
            return FrameRule(spec.get("task"), elements, variants, bool(spec.get("approximate")), by_lemma)

        frames = {name: frame_rule(name, spec) for name, spec in data["frames"].items()}
        elements = {k: ElementRule.parse(v, f"{path}: element {k}") for k, v in data["elements"].items()}
        languages = {}
        for lang, pos in data["pos"].items():
            languages[lang] = LanguageRules(
                rooms=frozenset(w.lower() for w in data.get("rooms", {}).get(lang, ())),
                spatial_words={w.lower(): t for w, t in data.get("spatial_words", {}).get(lang, {}).items()},
                attribute_words={w.lower(): t for w, t in data.get("attribute_words", {}).get(lang, {}).items()},
                pronouns=frozenset(w.lower() for w in data.get("pronouns", {}).get(lang, ())),
                noun=frozenset(pos["noun"]), nominal_modifier=frozenset(pos["nominal_modifier"]),
                determiner=frozenset(pos["determiner"]), preposition=frozenset(pos["preposition"]),
                articles=frozenset(w.lower() for w in data.get("articles", {}).get(lang, ())),
                containment=frozenset(w.lower() for w in data.get("containment", {}).get(lang, ())),
                pronoun_pos=frozenset(pos["pronoun"]), head_final=bool(pos["head_final"]),
                expletive=frozenset(pos.get("expletive", ())), conjunction=frozenset(pos.get("conjunction", ())),
                attribute_prepositions=frozenset(
                    w.lower() for w in data.get("attribute_prepositions", {}).get(lang, ())),
                partitive=frozenset(w.lower() for w in data.get("partitive", {}).get(lang, ())),
                relative_pronouns=frozenset(w.lower() for w in data.get("relative_pronouns", {}).get(lang, ())))
        spec = data.get("nested") or {}
        nested = NestedRules(roles={k: tuple(v) for k, v in (spec.get("roles") or {}).items()},
                             room=spec.get("room"), attribute=spec.get("attribute"),
                             partitive=frozenset(spec.get("partitive") or ()), whole=frozenset(spec.get("whole") or ()),
                             relative=frozenset(spec.get("relative") or ()))
    except (KeyError, TypeError, AttributeError) as e:
        raise InputError(f"not a HuRIC mapping file (missing or malformed {e})", file=str(path),
                         fix="see schemas/mappings/huric.json for the layout") from None
    return HuricMapping(frames, elements, languages, path, nested)


@dataclass(frozen=True)
class TypeMap:
    """HuRIC entity types onto a detector vocabulary; with ``own`` the types are the vocabulary's classes."""

    vocabulary: str
    types: dict[str, str | None]  # normalised type name -> class (None: no class)
    own: bool = False
    classes: frozenset[str] = frozenset()  # with ``own``: the types the vocabulary file lists

    @staticmethod
    def normalise(name: str) -> str:
        return name.replace("_", "").replace(" ", "").lower()

    def label(self, entity_type: str) -> tuple[str | None, str]:
        """(class or None, why not) for an entity type."""
        if not entity_type:
            return None, "entity has no type"
        if self.own:
            return (entity_type, "") if entity_type in self.classes else (None, "type not in the vocabulary")
        key = self.normalise(entity_type)
        if key not in self.types:
            return None, "type not in the type map"
        cls = self.types[key]
        return (cls, "") if cls else (None, "type mapped to no class")


def load_type_map(vocabulary: str, path: Path | None = None) -> TypeMap:
    """The type map for ``vocabulary``: ``huric-types`` keeps the semantic-map types as classes; otherwise
    ``path`` or ``schemas/mappings/huric-types-<vocabulary name>.json``."""
    if vocabulary.split("@", 1)[0] == OWN_VOCABULARY and path is None:
        vocab = load_vocabulary(vocabulary)
        return TypeMap(vocab.key, {}, own=True, classes=vocab.class_names)
    vocab = load_vocabulary(vocabulary)
    path = Path(path) if path else schemas_dir() / "mappings" / f"huric-types-{vocab.name}.json"
    data = load_json(path, what="type map")
    if not isinstance(data, dict) or not isinstance(data.get("types"), dict):
        raise InputError("not a type map (no 'types' object)", file=str(path),
                         fix='a type map is {"vocabulary": "name@version", "types": {"Television": "tv", ...}}')
    named = data.get("vocabulary")
    if named and load_vocabulary(named).key != vocab.key:
        raise InputError(f"type map is for {named}, not {vocab.key}", file=str(path))
    types: dict[str, str | None] = {}
    for t, cls in data["types"].items():
        if cls is not None and cls not in vocab:
            raise InputError(f"type {t!r} maps to {cls!r}, which is not a class of {vocab.key}", file=str(path),
                             fix=f"use a class of {vocab.key} or null")
        types[TypeMap.normalise(t)] = cls
    return TypeMap(vocab.key, types)


# ----------------------------------------------------------------------------------------------- options & report

@dataclass(frozen=True)
class HuricOptions:
    spans: str = "tage"  # "tage" or "huric"
    keep_unmapped: bool = False
    resolve_pronouns: bool = False
    vocabulary: str | None = DEFAULT_VOCABULARY  # None: no grounding layer; "huric-types": the map's own types
    type_map: Path | None = None
    mapping: Path | None = None
    languages: tuple[str, ...] = ()  # empty: every language found


@dataclass
class FileProblem:
    file: str
    line: int | None
    message: str
    fix: str | None = None

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line else self.file
        return f"{where}: {self.message}" + (f" (fix: {self.fix})" if self.fix else "")


@dataclass
class HuricReport:
    files: int = 0
    converted: int = 0
    problems: list[FileProblem] = field(default_factory=list)
    examples: Counter = field(default_factory=Counter)  # language -> examples converted
    frames_mapped: Counter = field(default_factory=Counter)  # (huric frame, task type) -> n
    frames_unmapped: Counter = field(default_factory=Counter)  # huric frame -> n (dropped or kept)
    elements_mapped: Counter = field(default_factory=Counter)  # (huric element, argument type) -> n
    elements_unmapped: Counter = field(default_factory=Counter)  # huric element -> n (dropped or kept)
    anomalies: Counter = field(default_factory=Counter)  # what -> n
    pronouns: Counter = field(default_factory=Counter)  # resolved by grounding / by position / unresolved
    grounding: Counter = field(default_factory=Counter)  # tagged, and why not
    unmapped_types: Counter = field(default_factory=Counter)  # entity type -> n (grounded token, no class)
    nested: Counter = field(default_factory=Counter)  # argument type -> n read inside another's element
    relative: Counter = field(default_factory=Counter)  # relative-clause tasks folded / kept
    status: Counter = field(default_factory=Counter)
    comparison: "ReadmeComparison | None" = None

    def as_dict(self) -> dict:
        def keyed(c: Counter) -> dict:
            return {" -> ".join(k) if isinstance(k, tuple) else k: v for k, v in sorted(c.items())}
        return {
            "files": self.files, "converted": self.converted,
            "problems": [p.__dict__ for p in self.problems],
            "examples": dict(self.examples), "status": dict(self.status),
            "frames_mapped": keyed(self.frames_mapped), "frames_unmapped": keyed(self.frames_unmapped),
            "elements_mapped": keyed(self.elements_mapped), "elements_unmapped": keyed(self.elements_unmapped),
            "anomalies": keyed(self.anomalies), "pronouns": keyed(self.pronouns),
            "grounding": keyed(self.grounding), "unmapped_entity_types": keyed(self.unmapped_types),
            "nested_arguments": keyed(self.nested), "relative_clauses": keyed(self.relative),
            "readme_comparison": self.comparison.as_dict() if self.comparison else None,
        }


# ----------------------------------------------------------------------------------------------- spans

@dataclass
class _Sentence:
    """The tokens of one command with the language's POS classes, indexed 0-based."""

    tokens: tuple[Token, ...]
    rules: LanguageRules
    index_of: dict[int, int]  # HuRIC token id -> 0-based index

    def pos(self, i: int) -> str:
        return self.tokens[i].pos

    def word(self, i: int) -> str:
        return self.tokens[i].surface.lower()

    def lemma(self, i: int) -> str:
        return self.tokens[i].lemma.lower()

    def is_noun(self, i: int) -> bool:
        return self.pos(i) in self.rules.noun

    def is_pronoun(self, i: int) -> bool:
        return self.word(i) in self.rules.pronouns and (self.pos(i) in self.rules.pronoun_pos or not self.rules.pronoun_pos)

    def is_spatial(self, i: int) -> bool:
        """A spatial word followed by a preposition: "left" in "the left of", "centro" in "centro della"."""
        return (self.word(i) in self.rules.spatial_words and i + 1 < len(self.tokens)
                and self.pos(i + 1) in self.rules.preposition)

    def is_room(self, i: int) -> bool:
        return self.word(i) in self.rules.rooms or self.lemma(i) in self.rules.rooms


def _element_indices(sent: _Sentence, fe: FrameElement) -> list[int]:
    return sorted(sent.index_of[t] for t in fe.token_ids)


def find_head(sent: _Sentence, fe: FrameElement, anomalies: Counter) -> int:
    """The 0-based semantic head of an element: HuRIC's own when it lies inside the element, else the head
    noun of the first noun run (its last noun in a head-final language like English, its first in Italian)
    that is not a spatial word before a preposition ("nel *centro* della tavola" is about the table), else
    a pronoun, else the last content word."""
    idx = _element_indices(sent, fe)
    if fe.head is not None:
        h = sent.index_of.get(fe.head)
        if h is not None and h in idx:
            return h
        anomalies["semanticHead outside its element (head re-derived)"] += 1
    else:
        anomalies["element without semanticHead (head derived)"] += 1
    runs: list[list[int]] = []
    for i in idx:
        if sent.is_noun(i):
            if runs and runs[-1][-1] == i - 1:
                runs[-1].append(i)
            else:
                runs.append([i])
    for run in runs:
        head = run[-1] if sent.rules.head_final else run[0]
        if not sent.is_spatial(head) or run is runs[-1]:
            return head
    for i in idx:
        if sent.pos(i) in sent.rules.pronoun_pos or sent.is_pronoun(i):
            return i
    content = [i for i in idx if sent.pos(i) not in sent.rules.determiner | sent.rules.preposition]
    return (content or idx)[-1]


def tage_span(sent: _Sentence, fe: FrameElement, head: int, multiword: list[tuple[str, ...]]) -> Span:
    """The tagE argument span: the head with its nominal modifiers inside the element, without article.

    tagE drops articles but keeps other determiners: "the mug" -> "mug", but "my phone", "that person",
    "some bread" stay whole (as in the release)."""
    return _noun_phrase(sent, set(_element_indices(sent, fe)), head, multiword)


def _noun_phrase(sent: _Sentence, idx: set[int], head: int, multiword: list[tuple[str, ...]]) -> Span:
    """`tage_span` within the token indices ``idx`` (an element, or one phrase of it)."""
    if not sent.is_noun(head):
        return Span(start=head, end=head)
    mods = sent.rules.nominal_modifier
    start = end = head
    while start - 1 in idx and sent.pos(start - 1) in mods:
        start -= 1
    if start - 1 in idx and sent.pos(start - 1) in sent.rules.determiner:  # a determiner opens the phrase
        start -= 1
    if not sent.rules.head_final:  # Italian: adjectives follow the noun ("il libro blu")
        while end + 1 in idx and sent.pos(end + 1) in mods:
            end += 1
    # A multi-word name from the semantic map ("camera da letto", "living room") that covers the head and
    # lies inside the element widens the span to the whole name.
    words = [sent.word(i) for i in range(len(sent.tokens))]
    for name in multiword:
        n = len(name)
        for s in range(max(0, head - n + 1), head + 1):
            if tuple(words[s:s + n]) == name and all(i in idx for i in range(s, s + n)):
                start, end = min(start, s), max(end, s + n - 1)
    while start < head and sent.word(start) in sent.rules.articles:
        start += 1
    return Span(start=start, end=end)


def attribute_modifiers(sent: _Sentence, span: Span, head: int) -> list[Modifier]:
    """An attribute word inside the argument other than its head ("the *red* cup": isColour)."""
    return [Modifier(span=Span(start=i, end=i), type=sent.rules.attribute_words[sent.word(i)])
            for i in range(span.start, span.end + 1) if i != head and sent.word(i) in sent.rules.attribute_words]


def spatial_modifiers(sent: _Sentence, fe: FrameElement, span: Span, head: int) -> tuple[Modifier, ...]:
    """Modifiers, only where clear: a spatial word before the argument inside the element ("the *left* of",
    "in *front* of") when it is in the language's list and a preposition follows it; and an attribute word
    inside the argument other than its head ("the *red* cup": isColour), as the tagE release marks them."""
    out = attribute_modifiers(sent, span, head)
    for i in _element_indices(sent, fe):
        if i >= span.start:
            break
        if sent.is_spatial(i):
            out.append(Modifier(span=Span(start=i, end=i), type=sent.rules.spatial_words[sent.word(i)]))
    return tuple(out)


def _phrase_after(sent: _Sentence, idx: set[int], p: int) -> list[int]:
    """The tokens after the preposition at ``p`` up to the next preposition or the element's end."""
    out = []
    i = p + 1
    while i in idx and sent.pos(i) not in sent.rules.preposition:
        out.append(i)
        i += 1
    return out


def _phrase_head(sent: _Sentence, tokens: list[int]) -> int | None:
    """The head noun of the first noun run among ``tokens`` (its last noun in English), or None."""
    run: list[int] = []
    for i in tokens:
        if sent.is_noun(i):
            run.append(i)
        elif run:
            break
    if not run:
        return None
    return run[-1] if sent.rules.head_final else run[0]


def _conjuncts(sent: _Sentence, tokens: list[int]) -> list[list[int]]:
    parts: list[list[int]] = [[]]
    for i in tokens:
        if sent.pos(i) in sent.rules.conjunction:
            parts.append([])
        else:
            parts[-1].append(i)
    return [p for p in parts if p]


def partitive_span(sent: _Sentence, fe: FrameElement, span: Span) -> Span:
    """An object's phrase runs on through "of" inside its element: "a bottle *of wine*" (the release never ends
    a Theme just before "of")."""
    idx = set(_element_indices(sent, fe))
    end = span.end
    while end + 1 in idx and sent.word(end + 1) in sent.rules.partitive:
        head = _phrase_head(sent, _phrase_after(sent, idx, end + 1))
        if head is None:
            break
        end = head
    return Span(start=span.start, end=end)


def whole_span(sent: _Sentence, fe: FrameElement, span: Span) -> Span:
    """The phrase runs on to the end of its element, short of an attribute preposition ("with")."""
    idx = set(_element_indices(sent, fe))
    end = span.end
    while end + 1 in idx and sent.word(end + 1) not in sent.rules.attribute_prepositions:
        end += 1
    return Span(start=span.start, end=end)


def nested_arguments(sent: _Sentence, fe: FrameElement, arg_type: str, span: Span, head: int,
                     rules: NestedRules, multiword: list[tuple[str, ...]]) -> list["_Arg"]:
    """The arguments tagE reads inside one element besides its head's (see `NestedRules`): "to the bench *in the
    living room*" adds a coGoal and an Area on "living room"; "the man *with the green scarf*" a Category."""
    if arg_type not in rules.roles:
        return []
    idx = set(_element_indices(sent, fe))
    roles = list(rules.roles[arg_type])
    out: list[_Arg] = []

    def add(kind: str | None, tokens: list[int]) -> None:
        h = _phrase_head(sent, tokens)
        if kind is None or h is None:
            return
        np = _noun_phrase(sent, set(tokens), h, multiword)
        out.append(_Arg(fe, kind, np, h, tuple(attribute_modifiers(sent, np, h))))

    for p in sorted(i for i in idx if i > span.end and sent.pos(i) in sent.rules.preposition):
        tokens = _phrase_after(sent, idx, p)
        h = _phrase_head(sent, tokens)
        if h is None or sent.is_spatial(h):  # "on the *left side* of the sofa" is about the sofa
            continue
        if sent.word(p) in sent.rules.attribute_prepositions:
            for part in _conjuncts(sent, tokens):
                add(rules.attribute, part)
            continue
        add(roles.pop(0) if roles else None, tokens)
        if sent.is_room(h):
            add(rules.room, tokens)
    return out


def fold_relative(sent: _Sentence, per_task: list[tuple[Task, list["_Arg"]]], rules: NestedRules,
                  counts: Counter, clauses: Counter) -> tuple[list[tuple[Task, list["_Arg"]]], dict[int, int]]:
    """Fold each relative-clause task ("the radio *that is* on the shelf", a Being_located in HuRIC) into the task
    whose argument ends just before the relative pronoun: its Theme (the pronoun) goes, and its Source becomes
    the antecedent's first nested role (a Theme's Source, a Goal's coGoal); its other place arguments (Area,
    Containing_object) keep their type. The release makes 92 of its 95 such clauses no task. A clause without
    such an antecedent stays a task. Returns the tasks and, for every old task index, its new one."""
    folded: dict[int, int] = {}
    for k, (task, args) in enumerate(per_task):
        p = task.span.start - 1
        if task.type not in rules.relative or p < 0 or sent.word(p) not in sent.rules.relative_pronouns:
            continue
        hosts = [(j, a) for j, (_, other) in enumerate(per_task) if j != k and j not in folded
                 for a in other if a.span.end == p - 1 and not sent.is_pronoun(a.head)]
        if not hosts:
            clauses["kept as a task (no antecedent argument)"] += 1
            continue
        j, host = hosts[0]
        roles = rules.roles.get(host.type, ())
        for a in args:
            if a.span.start <= p:  # the pronoun itself ("that" as the clause's Theme)
                continue
            kind = (roles[0] if roles else None) if a.type == "Source" else a.type
            if kind is not None:
                per_task[j][1].append(_Arg(a.element, kind, a.span, a.head, a.modifiers))
                counts[kind] += 1
        folded[k] = j
        clauses["folded into their antecedent's task"] += 1
    kept = [k for k in range(len(per_task)) if k not in folded]
    new_index = {k: i for i, k in enumerate(kept)}
    index = {k: new_index.get(k, new_index.get(folded.get(k, -1), -1)) for k in range(len(per_task))}
    return [per_task[k] for k in kept], index


# ----------------------------------------------------------------------------------------------- conversion

@dataclass
class _Arg:
    element: FrameElement
    type: str
    span: Span
    head: int
    modifiers: tuple[Modifier, ...] = ()


def language_and_subset(path: Path, languages: Iterable[str]) -> tuple[str | None, str | None]:
    """HuRIC's layout says the language and subset: ``.../en/<subset>/x.hrc``, ``.../it/x.hrc``. The last
    folder named like a known language wins, so DIR may be the corpus, a language or a subset folder."""
    folders = Path(path).resolve().parts[:-1]
    known = set(languages)
    for i in range(len(folders) - 1, -1, -1):
        if folders[i] in known:
            return folders[i], folders[i + 1] if i + 1 < len(folders) else None
    return None, None


def _entity_dict(e) -> dict:
    d: dict[str, Any] = {"atom": e.atom, "type": e.type}
    refs = e.attributes.get("lexical_references")
    if refs:
        d["lexical_references"] = refs
    other = {k: (v[0] if len(v) == 1 else v) for k, v in e.attributes.items() if k != "lexical_references"}
    if other:
        d["attributes"] = other
    if e.coordinate:
        d["coordinate"] = e.coordinate
    return d


def _resolve_pronoun(sent: _Sentence, i: int, role: str, args: list[_Arg], atom_of: dict[int, str],
                     counts: Counter) -> _Arg | None:
    """The antecedent of the pronoun at ``i`` (an argument of type ``role``): a non-pronoun argument grounded
    to the same entity; else the nearest preceding noun argument of the same family (an object for an
    object, a place for a place: "take the box and inspect *it*", "look at the table and leave the box on
    *it*"); else the nearest preceding noun argument that is not the agent or recipient."""
    atom = atom_of.get(i)
    if atom:
        for a in args:
            if a.span.start < i and not sent.is_pronoun(a.head) and atom_of.get(a.head) == atom:
                counts["resolved through the lexical groundings"] += 1
                return a
    before = [a for a in args if a.span.end < i and sent.is_noun(a.head) and a.type not in _NOT_ANTECEDENTS]
    family = next((f for f in _FAMILIES if role in f), None)
    same = [a for a in before if family and a.type in family]
    if same:
        counts["resolved to the nearest preceding argument of the same kind"] += 1
        return max(same, key=lambda a: (a.span.end, -len(a.span)))
    if before:
        counts["resolved to the nearest preceding noun argument"] += 1
        return max(before, key=lambda a: (a.span.end, -len(a.span)))
    counts["left unresolved (no antecedent found)"] += 1
    return None


_NOT_ANTECEDENTS = frozenset({"Agent", "Recipient"})
_FAMILIES = (frozenset({"Theme", "Device", "Container_portal", "Containing_object", "Cotheme", "Category"}),
             frozenset({"Goal", "Source", "Area", "coGoal", "coSource"}))


def convert_example(ex: HuricExample, rel: Path, options: HuricOptions, mapping: HuricMapping,
                    type_map: TypeMap | None, report: HuricReport, lang: str = "en",
                    subset: str | None = None) -> Instruction:
    rules = mapping.language(lang)
    index_of = {t.id: i for i, t in enumerate(ex.tokens)}
    sent = _Sentence(ex.tokens, rules, index_of)
    tokens = tuple("_".join(t.surface.split()) for t in ex.tokens)
    notes: list[str] = list(ex.warnings)
    if ex.sentence and ex.sentence.split() != list(tokens):
        notes.append("the <sentence> differs from the joined tokens; the tokens are used")
        report.anomalies["sentence differs from its tokens"] += 1

    atoms = {e.atom: e for e in ex.entities}
    atom_of = {index_of[tid]: atom for tid, atom in ex.groundings}
    multiword = sorted({tuple(ref.lower().split()) for e in ex.entities
                        for ref in e.attributes.get("lexical_references", ()) if len(ref.split()) > 1},
                       key=len, reverse=True)

    tasks: list[Task] = []
    frames_out: list[dict] = []
    unmapped = False  # a frame or element without a tagE counterpart (dropped, or kept under its HuRIC name)
    all_args: list[_Arg] = []
    per_task: list[tuple[Task, list[_Arg]]] = []
    for frame in ex.frames:
        lu = sorted(index_of[t] for t in frame.lexical_unit)
        frame_rule, task_type = mapping.rule_for(frame, frozenset(sent.lemma(i) for i in lu))
        frame_record = {"frame": frame.name, "lexical_unit": [lu[0], lu[-1]], "elements": []}
        while len(lu) > 1 and sent.pos(lu[0]) in rules.expletive:  # "there is": tagE's task phrase is "is"
            lu = lu[1:]
        frames_out.append(frame_record)
        keep = task_type is not None or options.keep_unmapped
        if task_type is None:
            report.frames_unmapped[frame.name] += 1
            unmapped = True
            task_type = frame.name
        else:
            report.frames_mapped[(frame.name, task_type)] += 1
        names = {e.name for e in frame.elements}
        args: list[_Arg] = []
        for fe in frame.elements:
            idx = _element_indices(sent, fe)
            if idx != list(range(idx[0], idx[-1] + 1)):
                report.anomalies["element with non-contiguous tokens (gaps filled)"] += 1
            head = find_head(sent, fe, report.anomalies)
            frame_record["elements"].append({"element": fe.name, "start": idx[0], "end": idx[-1], "head": head})
            if not keep:
                continue
            # "in the bin" is a container, "in front of the door" is not
            inside = sent.word(idx[0]) in rules.containment and not any(sent.is_spatial(i) for i in idx if i < head)
            arg_type = mapping.element_type(frame_rule, fe.name, names, sent.is_room(head), inside)
            if arg_type is None:
                report.elements_unmapped[fe.name] += 1
                unmapped = True
                if not options.keep_unmapped:
                    continue
                arg_type = fe.name
            else:
                report.elements_mapped[(fe.name, arg_type)] += 1
            if options.spans == "tage":
                span = tage_span(sent, fe, head, multiword)
                if arg_type in mapping.nested.partitive:
                    span = partitive_span(sent, fe, span)
                if arg_type in mapping.nested.whole:
                    span = whole_span(sent, fe, span)
                mods = spatial_modifiers(sent, fe, span, head)
            else:
                span, mods = Span(start=idx[0], end=idx[-1]), ()
            args.append(_Arg(fe, arg_type, span, head, mods))
            for extra_type in mapping.also_types(frame_rule, fe.name, sent.is_room(head), inside):
                if extra_type != arg_type:
                    args.append(_Arg(fe, extra_type, span, head, mods))
                    report.elements_mapped[(fe.name, extra_type)] += 1
            if options.spans == "tage":
                for extra in nested_arguments(sent, fe, arg_type, span, head, mapping.nested, multiword):
                    args.append(extra)
                    report.nested[extra.type] += 1
        if keep:
            frame_record["task"] = len(per_task)
            per_task.append((Task(span=Span(start=lu[0], end=lu[-1]), type=task_type), args))
            all_args.extend(args)

    if options.spans == "tage" and mapping.nested.relative:
        per_task, index = fold_relative(sent, per_task, mapping.nested, report.nested, report.relative)
        for record in frames_out:
            if "task" in record:
                record["task"] = index[record["task"]]
        all_args = [a for _, args in per_task for a in args]

    if options.resolve_pronouns:
        for _, args in per_task:
            for a in args:
                if len(a.span) == 1 and sent.is_pronoun(a.span.start):
                    target = _resolve_pronoun(sent, a.span.start, a.type, all_args, atom_of, report.pronouns)
                    if target is not None:  # the antecedent's span, without its spatial modifiers
                        a.span, a.head, a.modifiers = target.span, target.head, ()

    for task, args in per_task:
        arguments = tuple(dict.fromkeys(Argument(span=a.span, type=a.type, modifiers=a.modifiers) for a in args))
        tasks.append(task.model_copy(update={"arguments": arguments}))

    grounding: tuple[GroundingLayer, ...] = ()
    if type_map is not None:
        if ex.groundings:
            grounding = (_grounding_layer(len(tokens), all_args, atom_of, atoms, type_map, report),)
        else:
            report.grounding["instructions without lexicalGroundings (no layer)"] += 1

    if not tasks:
        status = Status.todo
        notes.append("no frame has a tagE counterpart: the task layer is empty")
    elif unmapped:
        status = Status.needs_review
        notes.append("frames or frame elements without a tagE counterpart were "
                     + ("kept under their HuRIC names" if options.keep_unmapped else "dropped"))
    else:
        status = Status.done
    report.status[status.value] += 1

    # Everything the file said that the task layer does not: a downstream grounder needs the map, an
    # auditor the original frames (0-based token indices), and both the file, subset and language.
    extra: dict[str, Any] = {
        "version": VERSION, "language": lang, "subset": subset, "sentence": ex.sentence, "spans": options.spans,
        "frames": frames_out, "semantic_map": [_entity_dict(e) for e in ex.entities],
        "lexical_groundings": [{"token": index_of[t], "atom": a} for t, a in ex.groundings]}
    parts = ["huric", lang] + ([subset] if subset else []) + [ex.id]
    return Instruction(
        id="/".join(parts), text=" ".join(tokens), tokens=tokens, tasks=tuple(tasks), grounding=grounding,
        split=lang, status=status, annotator="huric",
        provenance=Provenance(corpus=CORPUS, original_id=ex.id, file=rel.as_posix(), extra=extra),
        notes=tuple(notes))


def _grounding_layer(n: int, args: list[_Arg], atom_of: dict[int, str], atoms: dict, type_map: TypeMap,
                     report: HuricReport) -> GroundingLayer:
    """Chunks over each argument's grounded head: the run of tokens grounded to the head's entity."""
    items: list[tuple[Span, str]] = []
    for a in args:
        atom = atom_of.get(a.head)
        if atom is None:
            inside = {atom_of[i] for i in range(a.span.start, a.span.end + 1) if i in atom_of}
            atom = inside.pop() if len(inside) == 1 else None
            if atom is None:
                report.grounding["arguments with no grounded token"] += 1
                continue
        entity = atoms.get(atom)
        if entity is None:
            report.grounding["groundings to an atom missing from the semantic map"] += 1
            continue
        label, why = type_map.label(entity.type)
        if label is None:
            report.grounding[f"arguments whose entity {why}"] += 1
            report.unmapped_types[entity.type or "(empty)"] += 1
            continue
        ids = [i for i in range(a.span.start, a.span.end + 1) if atom_of.get(i) == atom]
        start = end = ids[0] if a.head not in ids else a.head
        while start - 1 in ids:
            start -= 1
        while end + 1 in ids:
            end += 1
        items.append((Span(start=start, end=end), label))
        report.grounding["arguments grounded"] += 1
    tags, conflicts = tags_from_chunks(n, items)
    report.grounding["grounding conflicts (overlapping chunks of different classes)"] += len(conflicts)
    return GroundingLayer(vocabulary=type_map.vocabulary, tags=tags)


# ----------------------------------------------------------------------------------------------- corpus

def hrc_files(folder: Path) -> list[Path]:
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("not a folder", file=str(folder), fix="pass the HuRIC folder holding en/ and it/")
    files = sorted(folder.rglob("*.hrc"))
    if not files:
        raise InputError("no .hrc files under this folder", file=str(folder),
                         fix="pass the HuRIC 2.1 folder (holding en/<subset>/*.hrc and it/*.hrc)")
    return files


def iter_huric(folder: Path, options: HuricOptions, report: HuricReport) -> Iterator[Instruction]:
    """Convert every readable file; a broken one is recorded in ``report.problems`` and skipped."""
    folder = Path(folder)
    mapping = load_mapping(options.mapping)
    type_map = load_type_map(options.vocabulary, options.type_map) if options.vocabulary else None
    seen: set[str] = set()
    for path in hrc_files(folder):
        rel = path.relative_to(folder)
        lang, subset = language_and_subset(path, mapping.languages)
        if lang is None:
            lang = DEFAULT_LANGUAGE
            report.anomalies[f"file outside a language folder ({DEFAULT_LANGUAGE} assumed)"] += 1
        if options.languages and lang not in options.languages:
            continue
        report.files += 1
        try:
            ex = read_hrc(path, display=rel.as_posix())
            ins = convert_example(ex, rel, options, mapping, type_map, report, lang, subset)
        except HuricFileError as e:
            report.problems.append(FileProblem(e.file or rel.as_posix(), e.line, e.message, e.fix))
            continue
        if ins.id in seen:  # two files with one example id: keep both, told apart by file name
            ins = ins.model_copy(update={"id": f"{ins.id}~{path.stem}"})
            report.anomalies["duplicate example id (file name appended)"] += 1
        seen.add(ins.id)
        report.converted += 1
        report.examples[lang] += 1
        yield ins
    if report.converted == 0:  # raised inside the corpus writer, so nothing replaces the output folder
        if report.files == 0:
            raise InputError(f"no .hrc file in the languages asked for ({', '.join(options.languages)})",
                             file=str(folder), fix=f"languages here: {', '.join(sorted(mapping.languages))}")
        raise InputError("no file could be converted", file=str(folder),
                         fix="; ".join(str(p) for p in report.problems[:3]) or None)


class HuricConverter(Converter[HuricReport]):
    """A HuRIC 2.1 folder; ``huric-report.json`` beside the instruction files holds the report, with the
    counts compared against HuRIC's README (``readme``, default ``FOLDER/README.md``) where there is one."""

    def __init__(self, folder: Path | str, options: HuricOptions = HuricOptions(), readme: Path | None = None):
        if options.spans not in SPAN_MODES:
            raise InputError(f"unknown span convention {options.spans!r}", fix="use 'tage' or 'huric'")
        self.folder, self.options = Path(folder), options
        self.readme = Path(readme) if readme else self.folder / "README.md"
        self.info = CorpusInfo.from_recipe(CORPUS, version=VERSION)
        self.report = HuricReport()

    def inputs(self) -> tuple[Path, ...]:
        return (self.folder, self.readme)

    def instructions(self) -> Iterator[Instruction]:
        tables = read_readme_tables(self.readme) if self.readme.exists() else None
        counts = ConvertedCounts()
        for ins in iter_huric(self.folder, self.options, self.report):
            counts.add(ins)
            yield ins
        self.report.comparison = compare_with_readme(counts, tables, self.options.languages)

    def report_files(self) -> dict[str, str]:
        return {REPORT: json.dumps(self.report.as_dict(), indent=2, ensure_ascii=False) + "\n"}


def import_huric(folder: Path, out: Path, options: HuricOptions = HuricOptions(),
                 readme: Path | None = None, *, allow_empty: bool = False) -> HuricReport:
    """Convert a HuRIC folder into a tagE corpus at ``out`` and compare the result with HuRIC's README."""
    return import_corpus(HuricConverter(folder, options, readme), out, allow_empty=allow_empty)


# ----------------------------------------------------------------------------------------------- README check

@dataclass
class Disagreement:
    what: str  # "examples", "frame types", "predicates", "roles", "frame", "frame element"
    language: str
    name: str
    data: int
    readme: int
    data_sentences: int | None = None  # for frames: sentences holding the frame, when it differs from instances

    @property
    def difference(self) -> int:
        return self.data - self.readme

    def __str__(self) -> str:
        extra = f" ({self.data_sentences} sentences)" if self.data_sentences is not None else ""
        name = f" {self.name}" if self.name else ""
        return (f"{self.language} {self.what}{name}: data {self.data}{extra}, README {self.readme} "
                f"({self.difference:+d})")


@dataclass
class ReadmeComparison:
    readme_found: bool
    checked: int = 0
    agree: int = 0
    disagreements: list[Disagreement] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"readme_found": self.readme_found, "checked": self.checked, "agree": self.agree,
                "disagreements": [{**d.__dict__, "difference": d.difference} for d in self.disagreements]}


@dataclass
class ConvertedCounts:
    """Counts over the converted instructions, from each one's HuRIC provenance (what the README counts)."""

    examples: Counter = field(default_factory=Counter)  # language -> examples
    frames: Counter = field(default_factory=Counter)  # (language, frame) -> instances
    frame_sentences: Counter = field(default_factory=Counter)  # (language, frame) -> examples holding it
    elements: Counter = field(default_factory=Counter)  # (language, frame, element) -> n

    def add(self, ins: Instruction) -> None:
        extra = ins.provenance.extra if ins.provenance else {}
        lang = extra.get("language")
        if lang is None:
            return
        self.examples[lang] += 1
        names = set()
        for fr in extra.get("frames", ()):
            self.frames[(lang, fr["frame"])] += 1
            names.add(fr["frame"])
            for el in fr["elements"]:
                self.elements[(lang, fr["frame"], el["element"])] += 1
        for name in names:
            self.frame_sentences[(lang, name)] += 1


def compare_with_readme(counts: ConvertedCounts, tables: ReadmeTables | None,
                        languages: Iterable[str] = ()) -> ReadmeComparison:
    """The README's tables against the converted counts; ``languages`` (empty: all): those converted, the only ones
    whose tables are compared."""
    if tables is None:
        return ReadmeComparison(readme_found=False)
    cmp = ReadmeComparison(readme_found=True)
    asked = frozenset(languages)

    def check(what: str, lang: str, name: str, data: int, readme: int, sentences: int | None = None) -> None:
        if asked and lang not in asked:
            return
        cmp.checked += 1
        if data == readme:
            cmp.agree += 1
        else:
            cmp.disagreements.append(Disagreement(what, lang, name, data, readme,
                                                  sentences if sentences not in (None, data) else None))

    for lang, n in tables.examples.items():
        check("examples", lang, "", counts.examples[lang], n)
    for lang, n in tables.frame_types.items():
        check("frame types", lang, "", len({f for (lg, f) in counts.frames if lg == lang}), n)
    for lang, n in tables.predicates.items():
        check("predicates", lang, "", sum(v for (lg, _), v in counts.frames.items() if lg == lang), n)
    for lang, n in tables.roles.items():
        check("roles", lang, "", len({el for (lg, _, el) in counts.elements if lg == lang}), n)
    for (lang, frame), n in sorted(tables.frames.items()):
        check("frame", lang, frame, counts.frames[(lang, frame)], n, counts.frame_sentences[(lang, frame)])
    for (lang, frame), n in sorted(counts.frames.items()):  # frames in the data the README does not list
        if lang in tables.languages and (lang, frame) not in tables.frames:
            check("frame", lang, frame, n, 0)
    for key, n in sorted(tables.elements.items()):
        check("frame element", key[0], f"{key[1]}.{key[2]}", counts.elements[key], n)
    for key, n in sorted(counts.elements.items()):
        if key[0] in tables.languages and key not in tables.elements:
            check("frame element", key[0], f"{key[1]}.{key[2]}", n, 0)
    return cmp

