"""Name swaps: training instructions whose grounded object and location names are replaced by other names
(``train.augment``), so that grounding learns words the training split never uses or hardly grounds.

``train.augment_classes`` says which names: ``"same"``, another name of the same detector class; ``"role"``, a
name of a class drawn uniformly from those the training split grounds in arguments of the same type (the innermost
argument around the name: a Theme's cup may become a cd or a book, a Goal's table a shelf or a bed, a Recipient's
person stays a person). The tag follows the name. A class the training split grounds twice (``cd`` in release
train; 71 times in its test) then appears about as often as "table" in the swapped names.

A grounded name is a BIO chunk of the grounding layer (``B-mug I-mug``). Its replacement is drawn from the
class's names (tage_data/class_names.py: the class name, its lexicon, and those of the classes of other installed
vocabularies that map onto it: alfred-objects gives tage-release's ``chair`` "armchair", "recliner", "easy
chair", ...) and every name the training split grounds to the class. The tag stays; task and argument spans
around the name stretch or shrink with it. A name that a task or argument boundary cuts (a span starting or
ending inside it) is left alone, as there is no right place for that boundary in a replacement of another length.

The swaps are drawn from ``random.Random(f"{seed}:{epoch}:{index}")``, so a resumed run sees the instructions an
uninterrupted one would.
"""

from __future__ import annotations

import random
from collections import defaultdict
from dataclasses import dataclass
from functools import cache

from tage_data.class_names import class_names
from tage_data.grounding import chunks as bio_chunks

from .data import Example, Labels


@dataclass(frozen=True)
class Chunk:
    start: int  # first token
    end: int  # last token, inclusive
    tag: int  # index of its B- tag in Labels.tags


@cache
def _tag_index(labels: Labels) -> dict[str, int]:
    return {t: i for i, t in enumerate(labels.tags)}


def chunks(tags: list[int], labels: Labels) -> list[Chunk]:
    """The grounded names of one example (tage_data.grounding.chunks), with the index of each one's B- tag."""
    index = _tag_index(labels)
    return [Chunk(c.start, c.end, index["B-" + c.label]) for c in bio_chunks([labels.tags[t] for t in tags])]


def _roles(ex: Example, ch: Chunk) -> list[int]:
    """The argument labels of the innermost arguments (of any task) that hold the whole chunk; [] if none."""
    around = [a for args in ex.arguments for a in args if a[0] <= ch.start and ch.end <= a[1]]
    if not around:
        return []
    width = min(e - s for s, e, _ in around)
    return sorted({label for s, e, label in around if e - s == width})


class NameSwaps:
    """Every name of each class (as token tuples), and the swapping of an example's names.

    ``roles`` is None to swap a name for another of its class; otherwise argument label -> the B- tags of the
    classes to draw a replacement from (``train.augment_classes = "role"``)."""

    def __init__(self, names: dict[int, list[tuple[str, ...]]], labels: Labels,
                 roles: dict[int, list[int]] | None = None):
        least = 1 if roles is not None else 2  # a swap within a class needs a second name
        self.names = {tag: sorted(set(forms)) for tag, forms in names.items() if len(set(forms)) >= least}
        self.labels = labels
        named = set(self.names)
        self.roles = None if roles is None else \
            {r: sorted(set(tags) & named) for r, tags in roles.items() if set(tags) & named}

    @classmethod
    def build(cls, labels: Labels, examples: list[Example], classes: str = "same") -> "NameSwaps":
        if classes not in ("same", "role"):
            raise ValueError(f"classes must be 'same' or 'role', not {classes!r}")
        b_tag = _tag_index(labels)
        names: dict[int, list[tuple[str, ...]]] = defaultdict(list)
        for class_name, forms in class_names(labels.vocabulary).items():
            names[b_tag[f"B-{class_name}"]].extend(forms)
        roles: dict[int, set[int]] = defaultdict(set)
        for ex in examples:
            for ch in chunks(ex.tags, labels):
                names[ch.tag].append(tuple(w.lower() for w in ex.tokens[ch.start: ch.end + 1]))
                for role in _roles(ex, ch):
                    roles[role].add(ch.tag)
        return cls(names, labels, {r: sorted(t) for r, t in roles.items()} if classes == "role" else None)

    def __len__(self) -> int:
        return len(self.names)

    def _candidates(self, ex: Example, ch: Chunk) -> list[int]:
        """The classes (B- tags) a name may become: its own, or those of its argument type."""
        if ch.tag not in self.names:
            return []  # a class without names of its own (tage-release's unk) keeps its words
        if self.roles is None:
            return [ch.tag]
        return sorted({t for role in _roles(ex, ch) for t in self.roles.get(role, ())})

    def swap(self, ex: Example, rng: random.Random, p: float) -> Example:
        """``ex`` with each of its swappable names replaced, with probability ``p``, by another name (of its class,
        or of its argument type's classes)."""
        spans = [t[:2] for t in ex.tasks] + [a[:2] for args in ex.arguments for a in args]
        starts, ends = {s for s, _ in spans}, {e for _, e in spans}
        plan = []  # (chunk, B- tag, new words), left to right
        for ch in chunks(ex.tags, self.labels):
            classes = self._candidates(ex, ch)
            if not classes or rng.random() >= p:
                continue
            if any(ch.start < s <= ch.end for s in starts) or any(ch.start <= e < ch.end for e in ends):
                continue  # a task or argument boundary falls inside the name
            current = tuple(w.lower() for w in ex.tokens[ch.start: ch.end + 1])
            tag = classes[0] if len(classes) == 1 else rng.choice(classes)
            choice = rng.choice(self.names[tag])
            if tag == ch.tag and choice == current:
                continue
            plan.append((ch, tag, choice))
        if not plan:
            return ex
        return _replace(ex, plan, self.labels)


def _replace(ex: Example, plan: list, labels: Labels) -> Example:
    """Replace each chunk of ``plan`` by its class's words (chunk, B- tag, words), shifting every token index
    after it."""
    tokens, tags = [], []
    new_index = []  # old token index -> new index of that token (for tokens outside the replaced chunks)
    new_end = {}  # old last token of a replaced chunk -> new last token
    at = 0
    for ch, tag, words in plan:
        for i in range(at, ch.start):
            new_index.append(len(tokens))
            tokens.append(ex.tokens[i])
            tags.append(ex.tags[i])
        first = len(tokens)
        inside = _tag_index(labels)["I-" + labels.tags[tag][2:]]
        tokens.extend(words)
        tags.extend([tag] + [inside] * (len(words) - 1))
        new_index.extend([first] * (ch.end - ch.start + 1))
        new_end[ch.end] = len(tokens) - 1
        at = ch.end + 1
    for i in range(at, len(ex.tokens)):
        new_index.append(len(tokens))
        tokens.append(ex.tokens[i])
        tags.append(ex.tags[i])

    def span(start: int, end: int, label: int) -> tuple[int, int, int]:
        return new_index[start], new_end.get(end, new_index[end]), label

    return Example(tokens, [span(*t) for t in ex.tasks], [[span(*a) for a in args] for args in ex.arguments],
                   tags, ex.id, ex.grounded)


def epoch_examples(examples: list[Example], swaps: NameSwaps | None, p: float, seed: int, epoch: int):
    """A function from an example's index to the example this epoch trains on."""
    if swaps is None or p <= 0:
        return lambda i: examples[i]
    return lambda i: swaps.swap(examples[i], random.Random(f"{seed}:{epoch}:{i}"), p)
