"""The names a detector vocabulary gives each of its classes, and where they occur in an instruction.

A class's names are its own name ("alarm_clock" read as "alarm clock"), its lexicon, and the lexicons of the
classes of other installed vocabularies that map onto it (``maps_from``: alfred-objects gives tage-release's
``cd`` "compact disc", "disc", "disk"). Two things use them:

* name swaps (tage_model/augment.py) draw replacements from them;
* the grounding head's lexicon prior (``model.lexicon``, tage_model/model.py): each word gets, for every class
  whose name it begins or continues, the tag that names it (``B-cd``, ``I-alarm_clock``), and the head adds a
  learned bias to those tags' logits. The bias is one for all classes, so what training learns from the common
  classes' names ("table", "cup") carries over to a class whose name it hardly shows ("cd": twice in release
  train, 59 times in its test).

A model's table of names is saved beside its weights (``lexicon.json``), so a later edit of an installed
vocabulary's lexicons does not change what a trained model reads.
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import torch

from tage_data.errors import InputError
from tage_data.inventory import installed_vocabularies, load_vocabulary
from tage_data.regrounding import normalise_word

LEXICON_FILE = "lexicon.json"


def class_names(vocabulary: str) -> dict[str, list[tuple[str, ...]]]:
    """class -> its names as lower-case word tuples (in the order above; a name may repeat)."""
    voc = load_vocabulary(vocabulary)
    names: dict[str, list[tuple[str, ...]]] = defaultdict(list)

    def add(class_name: str, phrase: str) -> None:
        words = tuple(phrase.replace("_", " ").lower().split())
        if class_name in voc and words:
            names[class_name].append(words)

    for c in voc.classes:
        add(c.name, c.name)
        for phrase in c.lexicon:
            add(c.name, phrase)
    prefix = voc.key + ":"
    for other in installed_vocabularies().values():
        for c in other.classes:
            for source in c.maps_from:
                if source.startswith(prefix):
                    for phrase in c.lexicon:  # (its own class names are not phrases: "AlarmClock")
                        add(source[len(prefix):], phrase)
    return dict(names)


class ClassLexicon:
    """Name (a tuple of normalised words) -> the classes it names; finds the names in tokenised instructions."""

    def __init__(self, vocabulary: str, phrases: dict[tuple[str, ...], tuple[str, ...]]):
        self.vocabulary = vocabulary
        self.phrases = phrases
        self.longest = max((len(p) for p in phrases), default=0)

    @classmethod
    def of(cls, vocabulary: str) -> "ClassLexicon":
        """The names of ``vocabulary``'s classes, from the installed vocabularies as they are now."""
        phrases: dict[tuple[str, ...], set[str]] = defaultdict(set)
        for class_name, forms in class_names(vocabulary).items():
            for words in forms:
                phrases[tuple(normalise_word(w) for w in words)].add(class_name)
        return cls(load_vocabulary(vocabulary).key, {p: tuple(sorted(c)) for p, c in phrases.items()})

    def to_json(self) -> str:
        rows = [{"name": " ".join(p), "classes": list(c)} for p, c in sorted(self.phrases.items())]
        return json.dumps({"vocabulary": self.vocabulary, "names": rows}, indent=1) + "\n"

    @classmethod
    def from_file(cls, path: Path) -> "ClassLexicon":
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
            phrases = {tuple(r["name"].split()): tuple(r["classes"]) for r in data["names"]}
            return cls(data["vocabulary"], phrases)
        except FileNotFoundError:
            raise InputError(f"{LEXICON_FILE} is missing: the model was trained with model.lexicon = true",
                             file=str(path), fix="copy the whole model folder `tage train` wrote") from None
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
            raise InputError(f"not a lexicon file `tage train` wrote ({type(e).__name__}: {e})", file=str(path),
                             fix="copy the whole model folder `tage train` wrote") from None

    def find(self, tokens: Sequence[str]) -> list[tuple[int, int, tuple[str, ...]]]:
        """(first token, last token, classes) of each name in ``tokens``: left to right, the longest name at
        each place, names not overlapping ("alarm clock" is one name, not "alarm" then "clock")."""
        words = [normalise_word(t) for t in tokens]
        found, i = [], 0
        while i < len(words):
            for n in range(min(self.longest, len(words) - i), 0, -1):
                classes = self.phrases.get(tuple(words[i: i + n]))
                if classes:
                    found.append((i, i + n - 1, classes))
                    i += n
                    break
            else:
                i += 1
        return found

    def tag_positions(self, batch_tokens: Sequence[Sequence[str]], tags: Sequence[str]) -> torch.Tensor:
        """(X, 3) long: (instruction, word, tag) where a word begins (``B-c``) or continues (``I-c``) a name of
        class c. Positions, not a (B, N, K) mask: the mask would be almost all zeros, and allocating it costs
        more than the matching (5 ms for 64 instructions)."""
        index = {t: k for k, t in enumerate(tags)}
        on = []
        for b, tokens in enumerate(batch_tokens):
            for start, end, classes in self.find(tokens):
                for c in classes:
                    on.append((b, start, index[f"B-{c}"]))
                    on.extend((b, i, index[f"I-{c}"]) for i in range(start + 1, end + 1))
        return torch.tensor(on, dtype=torch.long).reshape(-1, 3)
