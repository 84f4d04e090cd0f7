"""Keys per instruction from nothing and from the model's suggestions: the keystroke oracle of issue 14.

    .venv/bin/python benchmarks/bench_keystrokes.py --corpus CORPUS --model MODEL_DIR [--split test] \\
        [--out keystrokes.json] [--limit N] [--expansions 4000] [--alignments 3]

CORPUS is an annotated corpus folder (e.g. the imported tagE release, or corpora/household/corpus); MODEL_DIR a
model folder `tage train` wrote (its ``best/``). The split's instructions are parsed with the model into
suggestion layers exactly as ``tage preannotate`` makes them (``Parser.parse_scored`` on the tokens, one torch
thread), then :mod:`keystroke_oracle` plans, for each gold instruction, the fewest default keys that reach its
gold annotation (a) from the empty instruction and (b) from the instruction carrying its suggestions, and
replays every plan in a real annotator session to confirm that it reaches gold (``replay mismatches`` must be
0: a mismatch is a bug of the oracle). Keys are counted from the open instruction screen to the annotation
equal to gold; the ``enter`` that opens it and the final ``d`` are left out (the same for both).

Printed: n; mean and median keys per instruction for (a) and (b); the ratio of the medians; the share of
instructions where ``A`` alone gives gold; how (b) was reached (build / accept_all / accept_some); how many
plans are proven optimal within the oracle's searched moves and, for the others, the proven lower bound; the
replay mismatches; the CPU flags and the load average. ``--out`` gets one JSON object per instruction (keys,
strategy, the plans themselves) with the summary.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))


def suggestion_layers(model_dir: Path, golds: list, batch_size: int = 64) -> tuple[list, object, float]:
    """One suggestion layer per instruction, as ``tage preannotate`` makes it (one torch thread)."""
    from tage_data.extras import require

    require("model", "the keystroke benchmark")
    from tage_model.predict import Parser

    parser = Parser.from_pretrained(model_dir, threads=1)
    identity = parser.identity()
    t0 = time.perf_counter()
    scored = parser.parse_scored([" ".join(g.tokens) for g in golds], [g.id for g in golds], batch_size, model=identity)
    return [layer for _, layer in scored], identity, time.perf_counter() - t0


def summarise(results: list, mismatches_a: int, mismatches_b: int) -> dict:
    a = [r.empty.cost for r in results]
    b = [r.suggested.cost for r in results]
    strategies: dict[str, int] = {}
    for r in results:
        strategies[r.suggested.strategy] = strategies.get(r.suggested.strategy, 0) + 1
    med_a, med_b = statistics.median(a), statistics.median(b)
    return {
        "n": len(results),
        "empty": {"mean": round(statistics.mean(a), 2), "median": med_a, "exact": sum(r.empty.exact for r in results),
                  "floor_mean": round(statistics.mean(r.empty.floor for r in results), 2)},
        "suggested": {"mean": round(statistics.mean(b), 2), "median": med_b,
                      "exact": sum(r.suggested.exact for r in results),
                      "floor_mean": round(statistics.mean(r.suggested.floor for r in results), 2)},
        "ratio_of_medians": round(med_b / med_a, 3) if med_a else None,
        "accept_all_is_gold": round(sum(r.accept_all_is_gold for r in results) / len(results), 4),
        "strategies": strategies,
        "replay_mismatches": {"empty": mismatches_a, "suggested": mismatches_b},
    }


def main(argv: list[str] | None = None) -> int:
    from bench_inference import cpu_flags, cpu_name
    from tage_data import load
    from tage_data.atomic import atomic_write

    import keystroke_oracle as oracle

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--corpus", type=Path, required=True)
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--split", default="test")
    ap.add_argument("--out", type=Path, help="per-instruction results (JSON)")
    ap.add_argument("--limit", type=int, help="only the first N instructions of the split")
    ap.add_argument("--expansions", type=int, default=oracle.EXPANSIONS, help="search nodes before a plan is a bound")
    ap.add_argument("--alignments", type=int, default=oracle.ALIGNMENTS, help="matchings searched per strategy")
    ap.add_argument("--batch-size", type=int, default=64)
    args = ap.parse_args(argv)

    from tage_data.errors import TageError

    print(f"machine: {platform.platform()}; {cpu_name()}; {cpu_flags()}; load average {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} CPUs", flush=True)
    try:
        golds = load(args.corpus, split=args.split)[: args.limit]
        layers, identity, parse_s = suggestion_layers(args.model, golds, args.batch_size)
    except TageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"suggestions: {len(golds)} instructions of {args.corpus} ({args.split}) parsed by {identity.name} "
          f"in {parse_s:.1f} s (1 thread)", flush=True)

    t0 = time.perf_counter()
    results, planned, unplanned = [], [], []
    for i, (gold, layer) in enumerate(zip(golds, layers), 1):
        try:
            results.append(oracle.measure(gold, layer, expansions=args.expansions, k=args.alignments))
            planned.append((gold, layer))
        except oracle.OracleError as e:  # e.g. a type no picker offers: left out of the figures, listed
            unplanned.append(f"{gold.id}: {e}")
        if i % 50 == 0 or i == len(golds):
            print(f"  planned {i}/{len(golds)} ({time.perf_counter() - t0:.0f} s)", flush=True)
    plan_s = time.perf_counter() - t0
    golds, layers = [g for g, _ in planned], [lay for _, lay in planned]

    t0 = time.perf_counter()
    bad_a = oracle.replay([oracle.empty_start(g) for g in golds], [r.empty.keys for r in results], golds)
    bad_b = oracle.replay([oracle.empty_start(g, layer) for g, layer in zip(golds, layers)],
                          [r.suggested.keys for r in results], golds)
    replay_s = time.perf_counter() - t0
    summary = summarise(results, sum(x is not None for x in bad_a), sum(x is not None for x in bad_b))

    a, b = summary["empty"], summary["suggested"]
    print(f"n = {summary['n']}" + (f" ({len(unplanned)} left out: no plan reaches gold)" if unplanned else ""))
    for why in unplanned:
        print(f"  left out {why}")
    print(f"(a) from empty:       mean {a['mean']:.2f} keys, median {a['median']:g}; exact {a['exact']}/{summary['n']}"
          f" (mean lower bound {a['floor_mean']:.2f})")
    print(f"(b) from suggestions: mean {b['mean']:.2f} keys, median {b['median']:g}; exact {b['exact']}/{summary['n']}"
          f" (mean lower bound {b['floor_mean']:.2f})")
    print(f"ratio of medians (b)/(a): {summary['ratio_of_medians']}")
    print(f"A alone gives gold: {summary['accept_all_is_gold']:.1%}")
    print("(b) reached by: " + ", ".join(f"{k} {v}" for k, v in sorted(summary["strategies"].items())))
    print(f"replay mismatches: (a) {summary['replay_mismatches']['empty']}, (b) {summary['replay_mismatches']['suggested']}")
    for name, bad in (("a", bad_a), ("b", bad_b)):
        for g, why in zip(golds, bad):
            if why is not None:
                print(f"  mismatch ({name}) {g.id}: {why}")
    print(f"planning {plan_s:.0f} s, replay {replay_s:.0f} s; CPU flags: {cpu_flags()}; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} CPUs")

    if args.out:
        rows = []
        for r, why_a, why_b in zip(results, bad_a, bad_b):
            rows.append({**r.as_dict(), "replay_empty": why_a or "gold", "replay_suggested": why_b or "gold"})
        payload = {"corpus": str(args.corpus), "split": args.split, "model": {"name": identity.name,
                   "sha256": identity.sha256}, "summary": summary, "cpu_flags": cpu_flags(),
                   "load_average": os.getloadavg(), "left_out": unplanned, "instructions": rows}
        with atomic_write(args.out) as f:
            json.dump(payload, f, indent=1)
            f.write("\n")
        print(f"wrote {args.out}")
    return 1 if unplanned or summary["replay_mismatches"]["empty"] or summary["replay_mismatches"]["suggested"] else 0


if __name__ == "__main__":
    sys.exit(main())
