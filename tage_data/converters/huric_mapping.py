"""The HuRIC mapping, read from data: which tagE task each frame becomes and which argument each frame element
(``schemas/mappings/huric.json``), the per-language word classes the span rules use, and the entity type →
detector class map of the grounding layer (``schemas/mappings/huric-types-*.json``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..inventory import load_vocabulary
from ..jsonfile import load_json
from ..resources import schemas_dir
from .huric_xml import Frame

OWN_VOCABULARY = "huric-types"  # the semantic map's own entity types as a vocabulary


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
