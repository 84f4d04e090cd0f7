"""The one place that knows the inventories: task, argument and modifier types, and detector vocabularies.

They are data files under ``schemas/`` (``inventory/*.json`` and ``vocabularies/*.json``), installed with the
package (see :mod:`tage_data.resources`); set ``TAGE_SCHEMAS`` to point at another folder.
"""

from __future__ import annotations

import os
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
    def from_file(cls, path: Path | str) -> "Vocabulary":
        """The vocabulary in ``path``, checked: any problem is one :class:`InputError` naming the file and the fix."""
        path = Path(path)
        return _parse_vocabulary(load_json(path, what="vocabulary file"), path)

    def same_content(self, other: "Vocabulary") -> bool:
        """Same classes (with lexicons and maps) and unknown label: the same vocabulary, wherever its file is."""
        return (self.key, self.classes, self.unknown) == (other.key, other.classes, other.unknown)


_VOCABULARY_FIX = ('a vocabulary file is {"name": "kitchen", "version": "1", "unknown": "unk", '
                   '"classes": [{"name": "mug", "lexicon": ["cup"]}, ...]}')


def _label_problem(value: object) -> str | None:
    """Why ``value`` cannot be a vocabulary name, version, class or unknown label (they are written into BIO tags,
    name@version keys, maps_from references and CoNLL columns), or None."""
    if not isinstance(value, str):
        return f"is a {type(value).__name__}, not a string"
    if not value:
        return "is empty"
    if any(c.isspace() for c in value):
        return "holds whitespace"
    if "@" in value or ":" in value:
        return "holds '@' or ':' (they separate name@version:class)"
    return None


def _parse_vocabulary(data: object, path: Path) -> Vocabulary:
    def fail(message: str, fix: str = _VOCABULARY_FIX) -> InputError:
        return InputError(message, file=str(path), fix=fix)

    if not isinstance(data, dict):
        raise fail("not a vocabulary file: expected a JSON object")
    for key in ("name", "version"):
        if key not in data:
            raise fail(f"not a vocabulary file: it has no {key!r}")
        problem = _label_problem(data[key])
        if problem:
            raise fail(f"the vocabulary's {key} {data[key]!r} {problem}",
                       fix='write the version as a string, e.g. "version": "1"' if key == "version" else _VOCABULARY_FIX)
    unknown = data.get("unknown", "unk")
    problem = _label_problem(unknown)
    if problem:
        raise fail(f"the unknown label {unknown!r} {problem}", fix='write "unknown": "unk"')
    raw = data.get("classes")
    if not isinstance(raw, list):
        raise fail("'classes' must be a list of class objects")
    if not raw:
        raise fail("the vocabulary has no classes")
    classes: list[DetectorClass] = []
    seen: set[str] = set()
    for i, c in enumerate(raw, 1):
        if not isinstance(c, dict) or "name" not in c:
            raise fail(f"class {i} must be an object with a 'name', not {c!r}")
        name = c["name"]
        problem = _label_problem(name)
        if problem:
            raise fail(f"class {i}: the name {name!r} {problem}", fix="class names are single words, e.g. coffee_table")
        if name == "O":
            raise fail("class 'O' would read as the BIO tag for 'no object'", fix="rename the class")
        if name == unknown:
            raise fail(f"class {name!r} is also the vocabulary's unknown label",
                       fix="rename the class, or choose another 'unknown'")
        if name in seen:
            raise fail(f"class {name!r} is listed twice", fix="merge the two entries (their lexicons too)")
        seen.add(name)
        classes.append(DetectorClass(name, _strings(c, "lexicon", path), _strings(c, "maps_from", path)))
    return Vocabulary(name=data["name"], version=data["version"], classes=tuple(classes), unknown=unknown,
                      description=str(data.get("description", "")), path=path)


def _strings(c: dict, key: str, path: Path) -> tuple[str, ...]:
    """A list of strings (a lone string "sofa" would otherwise be read as the letters s, o, f, a)."""
    value = c.get(key, [])
    if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
        raise InputError(f"class {c.get('name')!r}: {key!r} must be a list of strings, not {value!r}",
                         file=str(path), fix=f'write "{key}": ["...", "..."]')
    return tuple(value)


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
    """The task, argument and modifier type inventories (from ``root``, default the installed schemas)."""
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
def _installed(root: Path) -> dict[str, Vocabulary]:
    """name@version -> vocabulary, for the files in ``root/vocabularies`` (two files with one key are refused)."""
    out: dict[str, Vocabulary] = {}
    for f in vocabulary_files(root):
        v = Vocabulary.from_file(f)
        if v.key in out:
            raise InputError(f"{v.key} is installed twice: {out[v.key].path.name} and {f.name}", file=str(f),
                             fix="remove one of the files, or give it another version")
        out[v.key] = v
    return out


def installed_vocabularies() -> dict[str, Vocabulary]:
    """The vocabularies of ``schemas/vocabularies``, by name@version."""
    return _installed(schemas_dir())


def load_vocabulary_file(path: Path | str) -> Vocabulary:
    """A vocabulary file a user gave (``--vocabulary kitchen.json``), checked, and refused when its name@version
    is that of an installed vocabulary but its content is not: grounding layers carry only the name@version, so
    such a file would silently replace the installed vocabulary's layer with another one. Read again when the
    file changes (an annotator session or a test may edit it)."""
    try:
        st = os.stat(path)
    except OSError:
        return _vocabulary_file(str(path), 0, 0)  # from_file says what is wrong
    return _vocabulary_file(str(path), st.st_mtime_ns, st.st_size)


@cache
def _vocabulary_file(path: str, _mtime_ns: int, _size: int) -> Vocabulary:
    vocab = Vocabulary.from_file(path)
    installed = installed_vocabularies().get(vocab.key)
    if installed is not None and not installed.same_content(vocab):
        raise InputError(f"this file calls itself {vocab.key}, but the installed {vocab.key} ({installed.path}) "
                         "has other classes, lexicons or unknown label", file=str(path),
                         fix="give your vocabulary a name or version of its own (e.g. \"version\": \"2\")")
    return vocab


def load_vocabulary(name_or_path: str) -> Vocabulary:
    """A vocabulary by ``name``, ``name@version`` or file path (see :func:`load_vocabulary_file`)."""
    name_or_path = str(name_or_path)
    if name_or_path.endswith(".json") and os.path.exists(name_or_path):  # (the validator's hot path: no Path)
        return load_vocabulary_file(name_or_path)
    return _installed_vocabulary(name_or_path)


@cache
def _installed_vocabulary(name_or_key: str) -> Vocabulary:
    name, _, version = name_or_key.partition("@")
    installed = installed_vocabularies()
    for v in installed.values():
        if v.name == name and (not version or v.version == version):
            return v
    raise InputError(f"unknown detector vocabulary {name_or_key!r}",
                     fix=f"use one of: {', '.join(installed) or 'none'}, or the path of a vocabulary JSON file")


def find_vocabulary(key: str) -> Vocabulary | None:
    """Like :func:`load_vocabulary`, but None for an unknown one (a finding, not an error, to a validator)."""
    try:
        return load_vocabulary(key)
    except InputError:
        return None


DEFAULT_VOCABULARY = "tage-release@1"
