"""The split report for people: rich tables and an optional PNG of the per-type distributions."""

from __future__ import annotations

from pathlib import Path

from ..atomic import atomic_write
from .core import MIN_SUPPORT
from .overlap import MEASURES


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}"


def render(report: dict, console) -> None:
    from rich.table import Table

    names = [s["split"] for s in report["splits"]]
    labels = {e["label"]: e for e in report["labels"]}
    overlaps = {o["split"]: o for o in report["overlap"]["splits"]}

    t = Table(title=f"splits (seed {report['seed']}, {report['instructions']} instructions)", title_justify="left")
    for col in ("split", "target", "actual", "single %", "multi %", "nn-jaccard", "type-cov", "token-cov"):
        t.add_column(col, justify="left" if col == "split" else "right")
    single, multi = labels.get("tasks:single"), labels.get("tasks:multi")
    for j, s in enumerate(report["splits"]):
        o = overlaps.get(s["split"])
        nn = "–" if o is None else f"{o['nn_jaccard']:.3f}" + (f"±{o['nn_jaccard_error_95']:.3f}" if o["nn_jaccard_error_95"] else "")
        t.add_row(s["split"], str(s["target"]), str(s["instructions"]),
                  _pct(single["splits"][j]["share_of_split"]) if single else "–",
                  _pct(multi["splits"][j]["share_of_split"]) if multi else "–",
                  nn, "–" if o is None else f"{o['type_coverage']:.3f}", "–" if o is None else f"{o['token_coverage']:.3f}")
    console.print(t)

    t = Table(title="% of each split's instructions carrying a label (target: % in the whole corpus)",
              title_justify="left")
    for col in ("label", "n", "target", *names, "gap pp", "label gap pp"):
        t.add_column(col, justify="left" if col == "label" else "right")
    for e in report["labels"]:
        target = e["splits"][0]["target_share_of_split"] if e["splits"] else 0.0
        dev = max((abs(p["share_of_split"] - p["target_share_of_split"]) for p in e["splits"]
                   if p["share_of_split"] is not None), default=0.0)
        dev_label = max(abs(p["share_of_label"] - p["target_share_of_label"]) for p in e["splits"])
        small = e["label"].startswith("task:") and e["instances"] < MIN_SUPPORT
        t.add_row(e["label"] + ("*" if small else ""), str(e["instances"]), _pct(target),
                  *(_pct(p["share_of_split"]) for p in e["splits"]), f"{100 * dev:.2f}", f"{100 * dev_label:.2f}")
    console.print(t)
    console.print(f"[dim]* fewer than {MIN_SUPPORT} instances. gap pp: largest gap between a split's % and the "
                  f"target. label gap pp: largest gap between the share of the label's instances a split got and "
                  f"that split's share of the corpus.[/]")

    for kind, what in (("of_split", "share of a split"), ("of_label", "share of a type's instances")):
        d = report["largest_deviation"][f"task_types_min_{MIN_SUPPORT}"][kind]
        if d:
            console.print(f"largest deviation, task types with ≥ {MIN_SUPPORT} instances, {what}: "
                          f"[bold]{d['deviation_pp']:.2f} pp[/] ({d['label']} in {d['split']}: "
                          f"{_pct(d['actual'])} % vs {_pct(d['target'])} %)")
    leak = report["leakage"]
    console.print(f"leakage units: {leak['units']} ({leak['units_of_several_instructions']} of several instructions, "
                  f"holding {leak['instructions_in_such_units']}); texts or groups straddling splits: "
                  f"{leak['straddling_links']}")
    for c in report["overlap"]["ceilings"]:
        what = f"{c['measure']} ({MEASURES[c['measure']]}) of {c['split']}"
        if c["met"]:
            console.print(f"[green]✔[/] {what}: {c['after']:.3f} ≤ {c['ceiling']:g} "
                          f"(was {c['before']:.3f}; {c['swaps']} unit swaps)")
        else:
            console.print(f"[red]✘[/] {what}: {c['after']:.3f} > {c['ceiling']:g} — missed by "
                          f"{c['missed_by']:.3f} (was {c['before']:.3f}; {c['swaps']} unit swaps)")


def plot(report: dict, path: Path | str) -> None:
    """Grouped bars: each task type's share of every split, with the target drawn as a line."""
    from ..extras import require

    require("plot", "the split plot")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    entries = [e for e in report["labels"] if e["label"].startswith("task:") or e["label"].startswith("tasks:")]
    names = [s["split"] for s in report["splits"]]
    width = 0.8 / max(len(names), 1)
    fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(entries) + 2), 4.5), dpi=100)
    for j, n in enumerate(names):
        xs = [i + (j - (len(names) - 1) / 2) * width for i in range(len(entries))]
        ax.bar(xs, [100 * (e["splits"][j]["share_of_split"] or 0.0) for e in entries], width, label=n)
    for i, e in enumerate(entries):
        target = 100 * e["splits"][0]["target_share_of_split"]
        ax.hlines(target, i - 0.45, i + 0.45, colors="black", linewidth=1)
    ax.set_xticks(range(len(entries)))
    ax.set_xticklabels([e["label"].split(":", 1)[1] for e in entries], rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("% of the split's instructions")
    ax.set_title("task types per split (black line: share in the whole corpus)")
    ax.legend()
    fig.tight_layout()
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", metadata={"Software": None})
    plt.close(fig)
