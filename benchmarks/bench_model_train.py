"""Train tagE and the BIO baseline on the tagE release (train), select on dev, score on test.

    .venv/bin/python benchmarks/bench_model_train.py --out OUT --seeds 13 14 15

OUT is any folder with room for the imported release and one model folder per run (default:
``runs/bench-train`` in the checkout, which git ignores); benchmarks/bench_inference.py times
``OUT/tage-seed13/best``. Needs the release under ../shared (skips cleanly when absent). Prints the strict
F1 of the paper (without and with grounding, mean and spread over seeds), the span-exact score, and the
training time; writes everything to ``OUT/results.json`` and the test predictions to
``OUT/<run>/test-predictions-<precision>.jsonl`` (float32, and bfloat16 for the encoder where the CPU has it
natively). A finished run (``result.json`` present) is reused, so the script can be re-run to add seeds;
``--minutes`` (no limit by default) includes the dev evaluations. A run the limit stops has not finished the
recipe's schedule (the linear rate reaches 0 only at the end of the last epoch), so it is not the recipe's result:
the script says so loudly beside its figures. An earlier default of 30 minutes did that silently on a CPU
that needs 2 minutes an epoch.

``--huric`` also trains on the train split of HuRIC's English commands as benchmarks/bench_ood.py's
:func:`huric_split` builds it (``OUT/huric-split``; ``train.extra_corpora``, ``train.extra_splits=train``); its
test split stays out, for bench_ood.py's held-out row.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT / ".." / "shared"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))


def test_scores(run: Path, test: list, precision: str, model: str = "best") -> dict:
    """Strict and span-exact test scores of ``run/<model>`` with the encoder in ``precision``; predictions saved."""
    from tage_data.corpus import write_jsonl
    from tage_data.scoring import score_instructions
    from tage_model.predict import Parser

    parser = Parser.from_pretrained(run / model, precision=precision)
    preds = parser.parse_instructions(test)
    write_jsonl(run / f"test-predictions-{precision}{'' if model == 'best' else '-' + model}.jsonl", preds)
    scores = score_instructions(test, preds).as_dict()
    return {**{k: scores[k] for k in ("precision", "recall", "f1", "precision_grounded", "recall_grounded",
                                       "f1_grounded")}, "span_exact": scores["span_exact"]}


def run_one(kind: str, seed: int, minutes: float | None, corpus: Path, out: Path, overrides: list[str]) -> dict:
    from tage_data.corpus import read_instructions
    from tage_model.config import load_config
    from tage_model.predict import native_bfloat16
    from tage_model.train import train

    run = out / f"{kind}-seed{seed}"
    test = [i for i in read_instructions(corpus) if i.split == "test"]
    precisions = ["float32"] + (["bfloat16"] if native_bfloat16() else [])
    if (run / "result.json").exists():
        result = json.loads((run / "result.json").read_text())
    else:
        cfg = load_config(ROOT / "tage_model" / "configs" / f"{'tage' if kind == 'tage' else 'baseline'}.toml",
                          [f"train.corpus={corpus}", f"train.out={run}", f"train.seed={seed}",
                           *([f"train.max_minutes={minutes}"] if minutes else []), *overrides])
        t0 = time.monotonic()
        res = train(cfg)
        result = {"kind": kind, "seed": seed, "train_minutes": round((time.monotonic() - t0) / 60, 2),
                  "steps": res.steps, "best_epoch": res.best_epoch, "stopped_because": res.stopped_because,
                  "dev": res.best_dev, "config": cfg.to_dict()}
    # "test" is the float32 model; "test_by_precision" adds the encoder in bfloat16 where the CPU has it
    # (`tage predict`'s default there). Runs of an older version of this script get these filled in.
    by_precision = result.get("test_by_precision", {})
    for p in precisions:
        if p not in by_precision:
            by_precision[p] = test_scores(run, test, p)
    result["test_by_precision"] = by_precision
    result["test"] = {k: v for k, v in by_precision["float32"].items() if k != "span_exact"}
    result["test_span_exact"] = by_precision["float32"]["span_exact"]
    if (run / "averaged").is_dir() and "test_averaged" not in result:  # train.average_last: the averaged weights
        result["test_averaged"] = test_scores(run, test, "float32", "averaged")
        result["dev_averaged"] = json.loads((run / "averaged" / "metrics.json").read_text())["dev"]
    (run / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def spread(values: list[float]) -> str:
    if len(values) == 1:
        return f"{values[0]:.3f} (1 seed)"
    return f"{statistics.mean(values):.3f} ± {statistics.stdev(values):.3f} (n={len(values)})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench-train",
                    help="folder of the imported release and the runs (default: runs/bench-train in the checkout)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[13, 14, 15])
    ap.add_argument("--minutes", type=float, default=None, help="training wall-time limit per tagE run (default: none)")
    ap.add_argument("--baseline-minutes", type=float, default=None, help="per baseline run (default: --minutes)")
    ap.add_argument("--baseline-seeds", type=int, nargs="+", default=None, help="seeds of the baseline (default: --seeds)")
    ap.add_argument("--skip-baseline", action="store_true")
    ap.add_argument("--only-baseline", action="store_true")
    ap.add_argument("--set", nargs="*", action="extend", default=[],
                    help="config overrides for the tagE runs, e.g. train.head_lr=1e-3 (repeatable)")
    ap.add_argument("--baseline-set", nargs="*", action="extend", default=[],
                    help="config overrides for the baseline runs (repeatable)")
    ap.add_argument("--errata", action="store_true",
                    help="import the release with the errata that ship with tagE (tage import tage-release --errata)")
    ap.add_argument("--huric", action="store_true",
                    help="also train on the train split of HuRIC English (bench_ood.huric_split; ../shared needed)")
    args = ap.parse_args()

    release = SHARED / "corpora" / "tage-release"
    if not release.exists():
        print(f"skipped: the tagE release is not at {release}")
        return
    from tage_data.converters.release import REPAIR_LOG, import_release
    from tage_data.errata import bundled_errata

    corpus = args.out / "corpus"
    if not (corpus / "manifest.json").exists():
        import_release(release, corpus, errata=bundled_errata("tage-release") if args.errata else None)
    if args.huric:
        from bench_ood import huric_split

        if not (SHARED / "corpora" / "huric").exists():
            sys.exit(f"--huric: HuRIC is not at {SHARED / 'corpora' / 'huric'}")
        extra = huric_split(args.out, SHARED / "corpora" / "huric")
        args.set = [*args.set, f"train.extra_corpora={extra}", "train.extra_splits=train"]
    log = corpus / REPAIR_LOG
    corrected = log.is_file() and '"action": "corrected"' in log.read_text(encoding="utf-8")
    if corrected != args.errata:  # a corpus left by an earlier run with the other choice
        sys.exit(f"{corpus} was imported {'with' if corrected else 'without'} the errata; "
                 f"{'drop' if corrected else 'add'} --errata or use another --out")
    results = []
    kinds = ([] if args.only_baseline else ["tage"]) + ([] if args.skip_baseline else ["bio"])
    for kind in kinds:
        for seed in (args.seeds if kind == "tage" or args.baseline_seeds is None else args.baseline_seeds):
            minutes = args.minutes if kind == "tage" or args.baseline_minutes is None else args.baseline_minutes
            results.append(run_one(kind, seed, minutes, corpus, args.out,
                                   args.set if kind == "tage" else args.baseline_set))
            r = results[-1]
            epochs = len(json.loads((args.out / f"{kind}-seed{seed}" / "history.json").read_text())["history"])
            print(f"{kind} seed {r['seed']}: test F1 {r['test']['f1']:.3f} / grounded {r['test']['f1_grounded']:.3f}"
                  f"  (dev {r['dev'].get('f1', 0):.3f} / {r['dev'].get('f1_grounded', 0):.3f}; {r['train_minutes']:.1f} min, "
                  f"{r['steps']} steps, {epochs} evaluations, best epoch {r['best_epoch']}, {r['stopped_because']})", flush=True)
            if r["stopped_because"] == "max_minutes":
                print(f"  WARNING: the --minutes limit stopped this run before its schedule ended (best epoch "
                      f"{r['best_epoch']}): these figures are not the recipe's; run again without --minutes", flush=True)
            if "test_averaged" in r:
                ta, da = r["test_averaged"], r["dev_averaged"]
                print(f"  averaged weights (averaged/, tage.toml's train.result): test F1 {ta['f1']:.3f} / grounded {ta['f1_grounded']:.3f}  "
                      f"(dev {da['f1']:.3f} / {da['f1_grounded']:.3f})", flush=True)

    print(f"\nmachine: {platform.platform()}, {platform.processor() or platform.machine()}")
    print(f"{'model':<6} {'metric':<22} {'without grounding':<28} {'with grounding':<28}")
    summary = {}
    for kind in kinds:
        rs = [r for r in results if r["kind"] == kind]
        row = {}
        for m in ("precision", "recall", "f1"):
            a, b = [r["test"][m] for r in rs], [r["test"][f"{m}_grounded"] for r in rs]
            print(f"{kind:<6} {m:<22} {spread(a):<28} {spread(b):<28}")
            row[m] = a
            row[f"{m}_grounded"] = b
        se = [r["test_span_exact"]["tasks_and_arguments"]["f1"] for r in rs]
        seg = [r["test_span_exact"]["tasks_and_arguments_grounded"]["f1"] for r in rs]
        print(f"{kind:<6} {'span-exact F1':<22} {spread(se):<28} {spread(seg):<28}")
        if all("bfloat16" in r["test_by_precision"] for r in rs):
            a = [r["test_by_precision"]["bfloat16"]["f1"] for r in rs]
            b = [r["test_by_precision"]["bfloat16"]["f1_grounded"] for r in rs]
            print(f"{kind:<6} {'f1, encoder bfloat16':<22} {spread(a):<28} {spread(b):<28}")
        if all("test_averaged" in r for r in rs):
            a = [r["test_averaged"]["f1"] for r in rs]
            b = [r["test_averaged"]["f1_grounded"] for r in rs]
            print(f"{kind:<6} {'f1, averaged weights':<22} {spread(a):<28} {spread(b):<28}")
        print(f"{kind:<6} {'train minutes':<22} {spread([r['train_minutes'] for r in rs])}")
        summary[kind] = row
    (args.out / "results.json").write_text(json.dumps({"runs": results, "summary": summary}, indent=2) + "\n")
    print(f"\nresults: {args.out / 'results.json'}")


if __name__ == "__main__":
    main()
