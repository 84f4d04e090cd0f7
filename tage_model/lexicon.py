"""The names a detector vocabulary gives each of its classes (tage_data/class_names.py), as the model reads them.

Two things use them:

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
from collections.abc import Sequence
from pathlib import Path

import torch

from tage_data.class_names import NameTable
from tage_data.errors import InputError

LEXICON_FILE = "lexicon.json"


class ClassLexicon(NameTable):
    """The name table (tage_data/class_names.py) as the grounding head reads it: saved beside the weights,
    and turned into the tag positions of a batch."""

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
