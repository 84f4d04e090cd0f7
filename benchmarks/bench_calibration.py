"""Calibration of the confidence scores on a test split: expected calibration error (ECE) before calibration
(every temperature 1) and after (the temperatures stored in the model folder, fitted on dev), per kind of
element, and a reliability diagram.

    .venv/bin/python benchmarks/bench_calibration.py --model MODEL --corpus CORPUS [--split test] PNG [--json]

MODEL is a model folder with its ``calibration.json`` (``tage train`` writes it for ``best/`` at the end of a
run; ``tage calibrate --model MODEL --corpus CORPUS`` fits it for an older model). CORPUS holds the split
scored (default ``test``: never the dev split the temperatures were fitted on). PNG is where the diagram goes
(written atomically; needs the ``plot`` extra, matplotlib): one panel per kind (tasks, arguments, grounding
chunks), accuracy against mean score in 15 equal-width bins, before and after, with the diagonal of perfect
calibration and the share of elements per bin.

What "right" means for each kind is in tage_model/calibration.py: a task of gold span and type; an argument of
gold span and type in such a task; a grounding chunk of the gold layer.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TITLES = {"task": "tasks", "argument": "arguments (in their task)", "grounding": "grounding chunks"}


def measure(model: Path, corpus: Path, split: str) -> dict:
    from tage_data.errors import InputError
    from tage_data.corpus import iter_records
    from tage_model.calibration import KINDS, Temperatures, ece_table, observe, reliability, stack
    from tage_model.predict import Parser

    parser = Parser.from_pretrained(model, precision="float32")
    if parser.calibration is None:
        raise InputError("the model has no calibration.json", file=str(model),
                         fix=f"fit it on dev first: tage calibrate --model {model} --corpus {corpus}")
    gold = [r.instruction for r in iter_records(corpus) if r.instruction.split == split]
    if not gold:
        raise InputError(f"no instructions of split {split!r}", file=str(corpus), fix="check --split")
    s = stack(parser, observe(parser, gold))
    temps = {"before": Temperatures(), "after": parser.calibration.temperatures}
    correct = s.correct()
    bins = {when: {k: [b.__dict__ for b in reliability(s.scores(t)[k], correct[k])] for k in KINDS}
            for when, t in temps.items()}
    return {"model": str(model), "corpus": str(corpus), "split": split, "instructions": len(gold),
            "elements": {k: len(correct[k]) for k in KINDS},
            "accuracy": {k: round(float(correct[k].float().mean()), 4) if len(correct[k]) else None for k in KINDS},
            "temperatures": parser.calibration.temperatures.__dict__,
            "fitted_on": parser.calibration.fitted_on,
            "ece_before": ece_table(s, temps["before"]), "ece_after": ece_table(s, temps["after"]), "bins": bins}


def diagram(result: dict, png: Path) -> None:
    from tage_data.atomic import atomic_write
    from tage_data.extras import require

    require("plot", "the reliability diagram")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = list(TITLES)
    fig, axes = plt.subplots(1, len(kinds), figsize=(4.2 * len(kinds), 4.4), sharey=True)
    for ax, kind in zip(axes, kinds):
        n = result["elements"][kind]
        for when, colour, marker in (("before", "tab:red", "o"), ("after", "tab:blue", "s")):
            bins = [b for b in result["bins"][when][kind] if b["count"]]
            ece = result[f"ece_{when}"][kind]
            ax.plot([b["confidence"] for b in bins], [b["accuracy"] for b in bins], marker=marker, color=colour,
                    label=f"{when} (ECE {ece:.3f})")
        edges = [b["low"] for b in result["bins"]["after"][kind]]
        shares = [b["count"] / n if n else 0 for b in result["bins"]["after"][kind]]
        ax.bar(edges, shares, width=1 / len(edges), align="edge", color="tab:blue", alpha=0.15,
               label="share of elements (after)")
        ax.plot([0, 1], [0, 1], color="grey", linestyle="--", linewidth=1)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_title(f"{TITLES[kind]}, n = {n}")
        ax.set_xlabel("mean score in bin")
        ax.legend(loc="upper left", fontsize=8)
    axes[0].set_ylabel("share right")
    t = result["temperatures"]
    fig.suptitle(f"{result['split']} split of {result['corpus']} ({result['instructions']} instructions); "
                 f"temperatures task {t['task']:.2f}, argument {t['argument']:.2f}, grounding {t['grounding']:.2f} "
                 f"(fitted on {result['fitted_on'].get('split')})", fontsize=9)
    fig.tight_layout()
    with atomic_write(png, mode="wb") as f:
        fig.savefig(f, format="png", dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("png", type=Path, help="where the reliability diagram goes")
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--corpus", type=Path, required=True)
    ap.add_argument("--split", default="test")
    ap.add_argument("--json", action="store_true", help="print the whole result (bins included) as JSON")
    args = ap.parse_args(argv)

    from tage_data.errors import TageError

    try:
        result = measure(args.model, args.corpus, args.split)
        diagram(result, args.png)
    except TageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{result['split']} split, {result['instructions']} instructions; temperatures {result['temperatures']} "
          f"(fitted on {result['fitted_on']})")
    print(f"{'scores of':<12}{'elements':>9}{'right':>8}{'ECE before':>12}{'ECE after':>11}")
    for kind in (*TITLES, "all"):
        n = sum(result["elements"].values()) if kind == "all" else result["elements"][kind]
        acc = result["accuracy"].get(kind)
        print(f"{kind:<12}{n:>9}{'' if acc is None else f'{acc:.3f}':>8}"
              f"{result['ece_before'][kind]:>12.3f}{result['ece_after'][kind]:>11.3f}")
    print(f"reliability diagram: {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
