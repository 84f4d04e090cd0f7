"""Compact per-instruction features: everything the splitter needs, and nothing else.

The splitter never holds pydantic instructions. One streaming pass turns each instruction into

* ``labels`` — the ids of the stratification labels it carries (``task:Placing``, ``tasks:multi``, …);
* ``links`` — the keys that tie it to other instructions (its text's identity key, its provenance group), each
  stored as a 64-bit BLAKE2b digest (a collision could only merge two groups, never split one);
* ``tokens`` — the ids of the word types of its identity key (a sorted tuple of ints), for the overlap measures;
* ``kept`` — the split it must stay in (from ``--keep``), or ``-1``.

So a million instructions cost a few tuples of small ints each, and the benchmark measures the splitter
rather than the data model.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from dataclasses import dataclass, field

from ..model import Instruction
from ..text import identity_key

#: Which stratification label families exist, and what they mean.
LABEL_FAMILIES = {
    "tasks": "task:<Type> for every task type the instruction contains (Picking and Placing count for both)",
    "arity": "tasks:single / tasks:multi / tasks:none (how many tasks the instruction has)",
    "arguments": "arg:<Type> for every argument type the instruction contains",
    "corpus": "corpus:<name> from provenance.corpus",
}
DEFAULT_FAMILIES = ("tasks", "arity")

#: Provenance.extra keys that name a leakage group, in the order they are tried. The first one present wins;
#: without any, the provenance's original_id is the group (several instructions cut from one source example).
GROUP_KEYS = ("group", "trial", "trial_id", "example_id", "example")


def normalised_words(tokens: Iterable[str]) -> list[str]:
    """The words of an instruction's identity key (:func:`tage_data.text.identity_key`), in order: the text
    groups and the overlap measures then agree with the validator's duplicate and leakage checks
    (``["Pick-up", "the", "cup."]`` -> ``["pick", "up", "the", "cup"]``)."""
    return identity_key(" ".join(tokens)).split()


def group_of(ins: Instruction, group_keys: tuple[str, ...] = GROUP_KEYS) -> str | None:
    """The leakage group of an instruction: ``corpus|key=value`` from provenance, or None (its own group)."""
    prov = ins.provenance
    if prov is None:
        return None
    for key in group_keys:
        value = prov.extra.get(key)
        if value is not None and value != "":
            return f"{prov.corpus}|{key}={value}"
    if prov.original_id:
        return f"{prov.corpus}|original_id={prov.original_id}"
    return None


def link_digest(key: str) -> int:
    """A stable 64-bit digest of a link key (Python's own ``hash`` changes from run to run)."""
    return int.from_bytes(hashlib.blake2b(key.encode("utf-8"), digest_size=8).digest(), "little")


@dataclass
class Features:
    """Parallel lists, one entry per instruction, in corpus order."""

    labels: list[tuple[int, ...]] = field(default_factory=list)
    links: list[tuple[int, ...]] = field(default_factory=list)
    tokens: list[tuple[int, ...]] = field(default_factory=list)
    kept: list[int] = field(default_factory=list)
    texts: list[int] = field(default_factory=list)
    label_names: list[str] = field(default_factory=list)
    word_count: int = 0  # size of the word-id space

    def __len__(self) -> int:
        return len(self.labels)


class FeatureBuilder:
    """Interns labels and words while features are appended one instruction at a time."""

    def __init__(self, families: Iterable[str] = DEFAULT_FAMILIES, group_keys: tuple[str, ...] = GROUP_KEYS,
                 text_links: bool = True, text_min_words: int = 1):
        self.families = tuple(families)
        unknown = [f for f in self.families if f not in LABEL_FAMILIES]
        if unknown:
            raise ValueError(f"unknown label families {unknown}")
        self.group_keys = group_keys
        self.text_links = text_links
        self.text_min_words = text_min_words  # shorter identical texts ("turn left") do not tie groups together
        self.features = Features()
        self._label_ids: dict[str, int] = {}
        self._word_ids: dict[str, int] = {}

    def label_id(self, name: str) -> int:
        i = self._label_ids.get(name)
        if i is None:
            i = self._label_ids[name] = len(self.features.label_names)
            self.features.label_names.append(name)
        return i

    def word_ids(self, words: Iterable[str]) -> tuple[int, ...]:
        ids = self._word_ids
        out = set()
        for w in words:
            i = ids.get(w)
            if i is None:
                i = ids[w] = len(ids)
            out.add(i)
        return tuple(sorted(out))

    def label_names_of(self, ins: Instruction) -> list[str]:
        names: list[str] = []
        if "tasks" in self.families:
            names += sorted({f"task:{t.type}" for t in ins.tasks})
        if "arity" in self.families:
            n = len(ins.tasks)
            names.append("tasks:none" if n == 0 else "tasks:single" if n == 1 else "tasks:multi")
        if "arguments" in self.families:
            names += sorted({f"arg:{a.type}" for t in ins.tasks for a in t.arguments})
        if "corpus" in self.families and ins.provenance is not None:
            names.append(f"corpus:{ins.provenance.corpus}")
        return names

    def add(self, ins: Instruction, kept: int = -1) -> None:
        words = normalised_words(ins.tokens)
        links = []
        text = link_digest("text|" + " ".join(words)) if words else 0
        if self.text_links and words and len(words) >= self.text_min_words:
            links.append("text|" + " ".join(words))
        group = group_of(ins, self.group_keys)
        if group is not None:
            links.append("group|" + group)
        self.add_compact(tuple(sorted(self.label_id(n) for n in self.label_names_of(ins))),
                         tuple(map(link_digest, links)), self.word_ids(words), kept, text)

    def add_compact(self, labels: tuple[int, ...], links: tuple[int, ...], tokens: tuple[int, ...],
                    kept: int = -1, text: int = 0) -> None:
        """``text``: digest of the normalised text (0 for none), kept so the report can count identical texts
        in several splits even when they are not linked."""
        f = self.features
        f.texts.append(text)
        f.labels.append(labels)
        f.links.append(links)
        f.tokens.append(tokens)
        f.kept.append(kept)

    def build(self) -> Features:
        self.features.word_count = len(self._word_ids)
        return self.features
