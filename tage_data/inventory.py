"""The one place that knows the inventories: task, argument and modifier types, and detector vocabularies.

They are data files under ``schemas/`` (``inventory/*.json`` and ``vocabularies/*.json``), installed with the
package (see :mod:`tage_data.resources`); set ``TAGE_SCHEMAS`` to point at another folder.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from .errors import InputError
from .jsonfile import load_json
from .resources import schemas_dir


def _load_json(path: Path) -> dict:
    return load_json(path, what="inventory file",
                     fix="reinstall tagE, or set TAGE_SCHEMAS to a folder with inventory/ and vocabularies/")


@dataclass(frozen=True)
class DetectorClass:
    name: str
    lexicon: tuple[str, ...] = ()  # lexical references: synonyms, plural forms, multi-word names
    maps_from: tuple[str, ...] = ()  # classes of other vocabularies that map onto this one ("vocab:class")


@dataclass(frozen=True)
class Vocabulary:
    """A detector vocabulary: the classes BIO grounding tags may use."""

    name: str
    version: str
    classes: tuple[DetectorClass, ...]
    unknown: str = "unk"
    description: str = ""
    path: Path | None = None
    _names: frozenset[str] = field(default=frozenset(), repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_names", frozenset(c.name for c in self.classes))

    @property
    def key(self) -> str:
        return f"{self.name}@{self.version}"

    @property
    def class_names(self) -> frozenset[str]:
        return self._names

    def __contains__(self, label: str) -> bool:
        return label in self._names

    @property
    def tags(self) -> list[str]:
        """Every valid BIO tag, ``O`` first: K = 2 x classes + 1 (the paper's grounding head size)."""
        out = ["O"]
        for c in self.classes:
            out += [f"B-{c.name}", f"I-{c.name}"]
        return out

    @classmethod
    def from_file(cls, path: Path) -> "Vocabulary":
        data = _load_json(path)

        def strings(c: dict, key: str) -> tuple[str, ...]:
            value = c.get(key, [])
            if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
                raise InputError(f"class {c.get('name')!r}: {key!r} must be a list of strings", file=str(path),
                                 fix=f'write "{key}": ["...", "..."]')
            return tuple(value)

        try:
            classes = tuple(DetectorClass(c["name"], strings(c, "lexicon"), strings(c, "maps_from"))
                            for c in data["classes"])
            return cls(name=data["name"], version=str(data["version"]), classes=classes,
                       unknown=data.get("unknown", "unk"), description=data.get("description", ""), path=path)
        except (KeyError, TypeError) as e:
            raise InputError(f"not a vocabulary file (missing {e})", file=str(path),
                             fix="a vocabulary has 'name', 'version' and 'classes': [{'name': ...}]") from None


@dataclass(frozen=True)
class Inventory:
    task_types: tuple[str, ...]
    argument_types: tuple[str, ...]
    modifier_types: tuple[str, ...]
    modifier_variants: dict[str, str]  # variant spelling -> canonical name
    usual_arguments: dict[str, frozenset[str]]
    descriptions: dict[str, str]

    def canonical_type(self, name: str, kind: str) -> str | None:
        """The inventory's spelling of ``name`` when it differs only by case (or is a known variant)."""
        names = {"task": self.task_types, "argument": self.argument_types, "modifier": self.modifier_types}[kind]
        if kind == "modifier" and name in self.modifier_variants:
            return self.modifier_variants[name]
        folded = {n.lower(): n for n in names}
        return folded.get(name.lower())

    task_set: frozenset[str] = frozenset()
    argument_set: frozenset[str] = frozenset()
    modifier_set: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        object.__setattr__(self, "task_set", frozenset(self.task_types))
        object.__setattr__(self, "argument_set", frozenset(self.argument_types))
        object.__setattr__(self, "modifier_set", frozenset(self.modifier_types))


@cache
def load_inventory(root: Path | None = None) -> Inventory:
    root = root or schemas_dir()
    tasks = _load_json(root / "inventory" / "task_types.json")["task_types"]
    args = _load_json(root / "inventory" / "argument_types.json")["argument_types"]
    mods = _load_json(root / "inventory" / "modifier_types.json")["modifier_types"]
    variants = {v: m["name"] for m in mods for v in m.get("variants", ())}
    descriptions = {x["name"]: x.get("description", "") for x in [*tasks, *args, *mods]}
    return Inventory(
        task_types=tuple(t["name"] for t in tasks),
        argument_types=tuple(a["name"] for a in args),
        modifier_types=tuple(m["name"] for m in mods),
        modifier_variants=variants,
        usual_arguments={t["name"]: frozenset(t.get("usual_arguments", ())) for t in tasks},
        descriptions=descriptions,
    )


def vocabulary_files(root: Path | None = None) -> list[Path]:
    return sorted(((root or schemas_dir()) / "vocabularies").glob("*.json"))


@cache
def load_vocabulary(name_or_path: str) -> Vocabulary:
    """A vocabulary by ``name``, ``name@version`` or file path."""
    p = Path(name_or_path)
    if p.suffix == ".json" and p.exists():
        return Vocabulary.from_file(p)
    name, _, version = name_or_path.partition("@")
    for f in vocabulary_files():
        v = Vocabulary.from_file(f)
        if v.name == name and (not version or v.version == version):
            return v
    known = ", ".join(Vocabulary.from_file(f).key for f in vocabulary_files()) or "none"
    raise InputError(f"unknown detector vocabulary {name_or_path!r}",
                     fix=f"use one of: {known}, or the path of a vocabulary JSON file")


def find_vocabulary(key: str) -> Vocabulary | None:
    """Like :func:`load_vocabulary`, but None for an unknown one (a finding, not an error, to a validator)."""
    try:
        return load_vocabulary(key)
    except InputError:
        return None


DEFAULT_VOCABULARY = "tage-release@1"
