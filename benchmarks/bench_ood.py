"""Out-of-distribution check of issue 16: a model trained on the release, scored on instructions written apart from it.

    .venv/bin/python benchmarks/bench_ood.py --model OUT/tage-seed13/best [--model OUT/tage-seed14/best ...]

Scores each model (strict F1 of the paper, without and with grounding; tage_data.scoring) on

* the release's test split (the reference);
* the household corpus's test split (corpora/household/corpus: written for this project, new wording, the
  release's inventories);
* the HuRIC 2.1 English commands converted by ``tage import huric --resolve-pronouns`` whose lower-cased
  tokens match no instruction of any release split: the commands the release did not take. Pronouns are
  resolved because tagE resolves them (an "it" points at its antecedent's span), and the Italian commands
  are left out because the release and its encoder are English;
* those of them in the test split of :func:`huric_split`, the half the recipe's extra corpus holds out (a model
  trained with ``train.extra_corpora`` has learned the other half, so only this row measures it).

and prints each gap to the release test; also household test re-weighted to the release test's mix of task
types (``reweighted``): the household corpus covers the rare types about evenly, the release mostly four. The
HuRIC figure measures the model *and* the converter: the converter's own agreement with the release's annotation on the ~250 commands both have
(benchmarks/huric_vs_release.py, arguments F1) is printed beside it as the ceiling a perfect tagE-style
model would reach there. Needs ../shared (the release, HuRIC); skips cleanly when absent. One thread by
default (the machine is shared); CPU flags and load are printed with the figures.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT / ".." / "shared" / "corpora"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))


def key(ins) -> tuple[str, ...]:
    return tuple(t.lower() for t in ins.tokens)


def huric_not_in_release(release: list, huric_all: list) -> list:
    """The English HuRIC commands with a task whose lower-cased tokens match no release instruction. English only:
    the release is English, and so is the encoder (HuRIC's 241 Italian commands scored near 0)."""
    seen = {key(i) for i in release}
    return [i for i in huric_all
            if (i.provenance.extra or {}).get("language") == "en" and i.tasks and key(i) not in seen]


HURIC_RATIOS = "train=0.5,test=0.5"  # of `tage split` on HuRIC English: the recipe learns train, this check scores test
HURIC_SEED = 0


def huric_split(folder: Path, huric: Path = SHARED / "huric") -> Path:
    """HuRIC's English commands split as the recipe uses them (docs/model.md): ``tage import huric --resolve-pronouns
    -l en`` into ``folder/huric-en``, then ``tage split --ratios train=0.5,test=0.5 --seed 0`` into
    ``folder/huric-split``, which is returned (and reused when present). Training adds its train split
    (``train.extra_corpora``, ``train.extra_splits=train``); :func:`test_sets` holds its test split out."""
    from tage_data.converters.huric import HuricOptions, import_huric
    from tage_data.splitting import SplitOptions, parse_split_spec, split_corpus

    out = folder / "huric-split"
    if not (out / "manifest.json").exists():
        import_huric(huric, folder / "huric-en", HuricOptions(resolve_pronouns=True, languages=("en",)))
        split_corpus(folder / "huric-en", out, SplitOptions(spec=parse_split_spec(HURIC_RATIOS), seed=HURIC_SEED))
    return out


def test_sets(release: list, huric_all: list, held_out: frozenset[str] = frozenset()) -> dict[str, list]:
    """The test sets by name. ``held_out``: the ids of HuRIC's held-out split (:func:`huric_split`), scored apart
    from the whole set, since a model trained with the recipe's extra corpus has learned the rest."""
    from tage_data.corpus import read_instructions

    seen = {key(i) for i in release}
    household = [i for i in read_instructions(ROOT / "corpora" / "household" / "corpus") if i.split == "test"]
    english = [i for i in huric_all if (i.provenance.extra or {}).get("language") == "en"]
    huric = huric_not_in_release(release, huric_all)
    print(f"release test {sum(i.split == 'test' for i in release)}; household test {len(household)} "
          f"({sum(key(i) in seen for i in household)} also in the release); HuRIC converted {len(huric_all)} "
          f"({len(english)} English), {len(huric)} English with a task and not in the release, "
          f"{sum(i.id in held_out for i in huric)} of them in the held-out split")
    sets = {"release test": [i for i in release if i.split == "test"],
            "household test": [i for i in household if key(i) not in seen], "HuRIC not in the release": huric}
    if held_out:
        sets["HuRIC held out (split test)"] = [i for i in huric if i.id in held_out]
    return sets


def converter_ceiling(release: list, huric_all: list) -> float:
    """Arguments F1 of the HuRIC converter against the release annotation, on the commands both have."""
    from collections import Counter

    from huric_vs_release import prf, units

    first: dict = {}
    for ins in release:
        first.setdefault(key(ins), ins)
    pred, gold = Counter(), Counter()
    for c in huric_all:
        if key(c) in first:
            pred.update(units(c)["arguments"])
            gold.update(units(first[key(c)])["arguments"])
    return prf(pred, gold)[2]


def reweighted(scores: dict, reference: dict) -> tuple[float, float]:
    """Strict F1 (without, with grounding) of ``scores`` had its gold arguments come in ``reference``'s mix of task
    types: each type's hits, predictions and gold are scaled by (its share in the reference) / (its share here).
    The household corpus was written to cover every task type about evenly, while the release is three quarters
    motion, rotation, placing and picking, so its rare types (which score lowest) weigh far more in household
    test. This separates new wording from a new mix of types. (A prediction counts under its predicted type, a
    hit and a gold argument under the gold one, as in ``tage evaluate``'s per-type table.)"""
    out = []
    for layer in ("without_grounding", "with_grounding"):
        mine = {k: v[layer] for k, v in scores["per_task_type"].items() if v[layer]["gold"]}
        ref = {k: v[layer]["gold"] for k, v in reference["per_task_type"].items()}
        n_mine, n_ref = sum(v["gold"] for v in mine.values()), sum(ref.values())
        tp = pred = gold = 0.0
        for k, v in mine.items():
            w = (ref.get(k, 0) / n_ref) / (v["gold"] / n_mine)
            tp, pred, gold = tp + w * v["tp"], pred + w * v["pred"], gold + w * v["gold"]
        p, r = (tp / pred if pred else 0.0), (tp / gold if gold else 0.0)
        out.append(2 * p * r / (p + r) if p + r else 0.0)
    return out[0], out[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, nargs="+", required=True, help="model folders (a run's best/)")
    ap.add_argument("--release-corpus", type=Path, default=None,
                    help="the release imported by `tage import release` (default: imported into a temp folder)")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    if not (SHARED / "tage-release").exists() or not (SHARED / "huric").exists():
        print(f"skipped: the tagE release or HuRIC is not under {SHARED}")
        return
    from bench_inference import cpu_flags
    from tage_data.converters.huric import HuricOptions, HuricReport, iter_huric
    from tage_data.converters.release import import_release
    from tage_data.corpus import read_instructions
    from tage_data.scoring import score_instructions
    from tage_model.predict import Parser

    with tempfile.TemporaryDirectory() as tmp:
        corpus = args.release_corpus
        if corpus is None:
            corpus = Path(tmp) / "release"
            import_release(SHARED / "tage-release", corpus)
        release = read_instructions(corpus)
        held_out = frozenset(i.id for i in read_instructions(huric_split(Path(tmp))) if i.split == "test")
    huric_all = list(iter_huric(SHARED / "huric", HuricOptions(resolve_pronouns=True), HuricReport()))  # used twice
    sets = test_sets(release, huric_all, held_out)
    ceiling = converter_ceiling(release, huric_all)
    mixed = "household test, release's type mix"
    sizes = {**{name: len(gold) for name, gold in sets.items()}, mixed: len(sets["household test"])}
    results: dict[str, list[tuple[float, float]]] = {name: [] for name in sizes}
    for folder in args.model:
        parser = Parser.from_pretrained(folder, threads=args.threads, precision="float32")
        scores = {}
        for name, gold in sets.items():
            s = scores[name] = score_instructions(gold, parser.parse_instructions(gold)).as_dict()
            results[name].append((s["f1"], s["f1_grounded"]))
            print(f"{folder}: {name} (n={len(gold)}): F1 {s['f1']:.3f}, grounded {s['f1_grounded']:.3f}", flush=True)
        results[mixed].append(reweighted(scores["household test"], scores["release test"]))
        print(f"{folder}: {mixed}: F1 {results[mixed][-1][0]:.3f}, grounded {results[mixed][-1][1]:.3f}", flush=True)

    def fmt(xs: list[float]) -> str:
        return f"{statistics.mean(xs):.3f}" + (f" ± {statistics.stdev(xs):.3f}" if len(xs) > 1 else "")

    ref = [statistics.mean(v) for v in zip(*results["release test"])]
    print(f"\n{'test set':<36} {'n':>5}  {'F1':<14} {'grounded F1':<14} gap to the release test (F1 / grounded)")
    for name, rows in results.items():
        f1, g1 = [r[0] for r in rows], [r[1] for r in rows]
        gap = f"{statistics.mean(f1) - ref[0]:+.3f} / {statistics.mean(g1) - ref[1]:+.3f}"
        print(f"{name:<36} {sizes[name]:>5}  {fmt(f1):<14} {fmt(g1):<14} {gap}")
    print(f"(HuRIC: the converter itself agrees with the release annotation at arguments F1 {ceiling:.3f} on the "
          f"commands both have; {len(args.model)} model(s), float32, {args.threads} thread(s); CPU flags: "
          f"{cpu_flags()}; load average {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()
