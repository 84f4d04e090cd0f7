"""The names a detector vocabulary gives each of its classes, and where they occur in an instruction.

A class's names are its own name ("alarm_clock" read as "alarm clock"), its lexicon, and the lexicons of the
classes of other installed vocabularies that map onto it (``maps_from``: alfred-objects gives tage-release's
``cd`` "compact disc", "disc", "disk"). One table serves three readers: the validator's grounding-name checks
(:mod:`tage_data.grounding_names`), the model's name swaps (tage_model/augment.py) and its lexicon prior
(tage_model/lexicon.py, which saves the table beside a model's weights).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

from .inventory import Vocabulary, installed_vocabularies, load_vocabulary
from .regrounding import normalise_word


def class_names(vocabulary: str | Vocabulary) -> dict[str, list[tuple[str, ...]]]:
    """class -> its names as lower-case word tuples (in the order above; a name may repeat)."""
    voc = vocabulary if isinstance(vocabulary, Vocabulary) else load_vocabulary(vocabulary)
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


class NameTable:
    """Name (a tuple of normalised words) -> the classes it names; finds the names in tokenised instructions."""

    def __init__(self, vocabulary: str, phrases: dict[tuple[str, ...], tuple[str, ...]]):
        self.vocabulary = vocabulary
        self.phrases = phrases
        self.longest = max((len(p) for p in phrases), default=0)

    @classmethod
    def of(cls, vocabulary: str | Vocabulary):
        """The names of ``vocabulary``'s classes, from the installed vocabularies as they are now."""
        voc = vocabulary if isinstance(vocabulary, Vocabulary) else load_vocabulary(vocabulary)
        phrases: dict[tuple[str, ...], set[str]] = defaultdict(set)
        for class_name, forms in class_names(voc).items():
            for words in forms:
                phrases[tuple(normalise_word(w) for w in words)].add(class_name)
        return cls(voc.key, {p: tuple(sorted(c)) for p, c in phrases.items()})

    def find(self, tokens: Sequence[str], plurals: bool = False) -> list[tuple[int, int, tuple[str, ...]]]:
        """(first token, last token, classes) of each name in ``tokens``: left to right, the longest name at
        each place, names not overlapping ("alarm clock" is one name, not "alarm" then "clock").

        With ``plurals`` a name's last word may also carry an English plural ending the table does not list
        ("cabinets", "glasses"); the model reads the table as it is, the validator's checks read it so."""
        words = [normalise_word(t) for t in tokens]
        found, i = [], 0
        while i < len(words):
            for n in range(min(self.longest, len(words) - i), 0, -1):
                classes = self._classes(words[i: i + n], plurals)
                if classes:
                    found.append((i, i + n - 1, classes))
                    i += n
                    break
            else:
                i += 1
        return found

    def _classes(self, words: list[str], plurals: bool) -> tuple[str, ...]:
        classes = self.phrases.get(tuple(words))
        if classes or not plurals:
            return classes or ()
        head, last = tuple(words[:-1]), words[-1]
        for singular in singulars(last):
            classes = self.phrases.get((*head, singular))
            if classes:
                return classes
        return ()


def singulars(word: str) -> list[str]:
    """The forms ``word`` may be the plural of, by the regular English endings ("boxes": "boxe", "box")."""
    out = []
    if len(word) > 3 and word.endswith("s") and not word.endswith("ss"):
        out.append(word[:-1])
        if word.endswith("es"):
            out.append(word[:-2])
        if word.endswith("ies"):
            out.append(word[:-3] + "y")
    return out
