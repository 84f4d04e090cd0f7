"""Why a model's grounded F1 is lower than its plain F1: its grounding errors, weighed against the training split.

    .venv/bin/python benchmarks/grounding_errors.py --corpus CORPUS --pred PREDICTIONS.jsonl [--split test]

CORPUS is a corpus folder with a train split and the gold of PREDICTIONS (e.g. the release imported by
`tage import tage-release`); PREDICTIONS are canonical instructions, such as the
``test-predictions-float32-averaged.jsonl`` that benchmarks/bench_model_train.py writes. The errors are those of
`tage evaluate`'s grounding table (arguments hit without grounding whose grounding is not the gold one), and
each is put in one of three groups by what the training split could have taught about its phrase's words
(lower-cased, leaving out a few function words):

* **learnable**: a word of the phrase has the gold's class in train (for a gold ``unk``: the word occurs in train
  and is never grounded there);
* **other class in train**: the phrase's words occur in train, but never with the gold's class (an annotation
  choice the training split does not show, e.g. another annotator's class for the same object);
* **unseen**: no word of the phrase occurs in train.

Only the first group can be fixed from this training split. Pure Python over the files; no model is run.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FUNCTION_WORDS = frozenset("a an the of to on in at by for from with and or it its this that these those my your me you "
                           "one some".split())
GROUPS = ("learnable", "other class in train", "unseen")


def train_labels(train: list, vocabulary: str) -> dict[str, Counter]:
    """word (lower-cased) -> Counter of the classes it is grounded to in ``train`` ("unk" where it is not)."""
    seen: dict[str, Counter] = {}
    for ins in train:
        layer = next((g for g in ins.grounding if g.vocabulary == vocabulary), None)
        tags = layer.tags if layer else ("O",) * len(ins.tokens)
        for word, tag in zip(ins.tokens, tags):
            seen.setdefault(word.lower(), Counter())["unk" if tag == "O" else tag[2:].lower()] += 1
    return seen


def group(phrase: str, gold: str, seen: dict[str, Counter]) -> str:
    """Which of GROUPS a grounding error of ``phrase`` (gold class ``gold``) falls in."""
    words = [w for w in phrase.lower().split() if w not in FUNCTION_WORDS] or phrase.lower().split()
    known = [seen[w] for w in words if w in seen]
    if not known:
        return "unseen"
    if gold == "unk":
        return "learnable" if any(set(c) == {"unk"} for c in known) else "other class in train"
    return "learnable" if any(gold in c for c in known) else "other class in train"


def breakdown(grounding: Counter, seen: dict[str, Counter]) -> tuple[Counter, dict[str, Counter]]:
    """Errors per group, and per group the (phrase, gold, predicted) errors; ``grounding`` is Scores.grounding."""
    per_group: Counter = Counter()
    examples: dict[str, Counter] = {g: Counter() for g in GROUPS}
    for (phrase, gold, pred), n in grounding.items():
        if gold != pred:
            g = group(phrase, gold, seen)
            per_group[g] += n
            examples[g][(phrase, gold, pred)] += n
    return per_group, examples


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--corpus", type=Path, required=True, help="corpus folder with the train split and the gold")
    ap.add_argument("--pred", type=Path, required=True, help="predicted instructions (.jsonl), ids as in the gold")
    ap.add_argument("--split", default="test")
    ap.add_argument("--top", type=int, default=8, help="examples shown per group")
    args = ap.parse_args()

    from tage_data.corpus import read_instructions
    from tage_data.evaluation import evaluate_rows, prediction_rows
    from tage_data.inventory import DEFAULT_VOCABULARY

    corpus = read_instructions(args.corpus)
    gold = [i for i in corpus if i.split == args.split]
    train = [i for i in corpus if i.split == "train"]
    if not gold or not train:
        sys.exit(f"{args.corpus}: needs a train split and a {args.split!r} split (found {len(train)} and {len(gold)})")
    rows = prediction_rows(gold, args.pred, DEFAULT_VOCABULARY, args.split)
    scores = evaluate_rows(gold, rows, DEFAULT_VOCABULARY)
    summary = scores.grounding_summary()
    per_group, examples = breakdown(scores.grounding, train_labels(train, DEFAULT_VOCABULARY))
    errors = sum(per_group.values())
    print(f"{args.pred}: {summary['hit_without_grounding']} arguments hit without grounding, {summary['right']} "
          f"with the gold grounding, {errors} not (missed {summary['missed']}, spurious {summary['spurious']}, "
          f"another class {summary['wrong_class']}); F1 {scores.strict.f1:.3f}, grounded {scores.strict_grounded.f1:.3f}")
    for g in GROUPS:
        shown = ", ".join(f"{phrase!r} {gold_}->{pred}" + (f" x{n}" if n > 1 else "")
                          for (phrase, gold_, pred), n in examples[g].most_common(args.top))
        print(f"  {g:<22} {per_group[g]:4d}  {shown}")


if __name__ == "__main__":
    main()
