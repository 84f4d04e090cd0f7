"""benchmarks/grounding_errors.py: sorting grounding errors by what the training split shows of their words."""

from __future__ import annotations

import importlib.util
from collections import Counter
from pathlib import Path

from tage_data.model import GroundingLayer, Instruction

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("grounding_errors", ROOT / "benchmarks" / "grounding_errors.py")
grounding_errors = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(grounding_errors)

VOCAB = "tage-release@1"


def _train(text: str, tags: list[str]) -> Instruction:
    tokens = text.split()
    return Instruction(id=f"t/{text}", text=text, tokens=tuple(tokens), tasks=(), split="train",
                       grounding=(GroundingLayer(vocabulary=VOCAB, tags=tuple(tags)),))


SEEN = grounding_errors.train_labels([
    _train("pick up the cup", ["O", "O", "O", "B-cup"]),
    _train("check your watch", ["O", "O", "O"]),
    _train("open the nightstand", ["O", "O", "B-drawer"]),
], VOCAB)


def test_words_are_grouped_by_what_train_grounds_them_to():
    group = grounding_errors.group
    assert group("the cup", "cup", SEEN) == "learnable"  # train grounds "cup" to cup
    assert group("the watch", "unk", SEEN) == "learnable"  # train never grounds "watch"
    assert group("watch", "watch", SEEN) == "other class in train"  # ...so a gold class for it is not taught
    assert group("nightstand", "unk", SEEN) == "other class in train"  # train grounds it, this gold does not
    assert group("the safe", "drawer", SEEN) == "unseen"  # "the" is a function word, "safe" never in train
    assert group("the", "unk", SEEN) == "learnable"  # only function words: then they are looked up themselves


def test_breakdown_counts_only_the_errors():
    grounding = Counter({("cup", "cup", "cup"): 5, ("safe", "drawer", "unk"): 3, ("watch", "watch", "unk"): 2})
    per_group, examples = grounding_errors.breakdown(grounding, SEEN)
    assert per_group == Counter({"unseen": 3, "other class in train": 2})
    assert examples["unseen"] == Counter({("safe", "drawer", "unk"): 3})
