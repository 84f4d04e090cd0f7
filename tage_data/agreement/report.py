"""The agreement report for people: rich tables, and a PNG of the pairwise matrices and per-type F1 (``plot``)."""

from __future__ import annotations

from pathlib import Path

from ..atomic import atomic_write
from ..extras import require
from .elements import TIERS


def _f(x: float | None) -> str:
    return "–" if x is None else f"{x:.3f}"


def _pair_rows(report: dict) -> list[tuple[str, dict]]:
    rows = [(f"{p['a']} – {p['b']}", p) for p in report["pairs"]]
    if len(report["pairs"]) > 1:
        rows.append(("overall", report["overall"]))
    return rows


def render(report: dict, console, show: int = 10) -> None:
    """Print the report; ``show`` disagreements at most."""
    from rich.table import Table

    t = Table(title="corpora", title_justify="left")
    for col in ("name", "path", "instructions", "worked on"):
        t.add_column(col, justify="left" if col in ("name", "path") else "right")
    for c in report["corpora"]:
        t.add_row(c["name"], c["path"], str(c["instructions"]), str(c["annotated"]))
    console.print(t)

    t = Table(title=f"F1 between annotators, exact / relaxed (overlapping spans); grounding: {report['vocabulary']}",
              title_justify="left")
    t.add_column("pair")
    t.add_column("compared", justify="right")
    for tier in TIERS:
        t.add_column(tier, justify="right")
    for label, p in _pair_rows(report):
        t.add_row(label, str(p["compared"]), *(f"{_f(p['tiers'][k]['f1_exact'])}/{_f(p['tiers'][k]['f1_relaxed'])}"
                                                for k in TIERS))
    console.print(t)

    views = sorted({v for p in report["pairs"] for v in p["alpha"]})
    if views:
        t = Table(title="per-token labels: Krippendorff's alpha (nominal) / Cohen's kappa", title_justify="left")
        t.add_column("pair")
        for v in views:
            t.add_column(v, justify="right")
        for label, p in _pair_rows(report):
            kappa = p.get("kappa")
            t.add_row(label, *(f"{_f(p['alpha'].get(v))}" + (f" / {_f(kappa.get(v))}" if kappa is not None else "")
                               for v in views))
        console.print(t)

    for key, title in (("per_task_type", "task tier by task type"), ("per_argument_type", "argument tier by argument type")):
        table = report["overall"][key]
        if not table:
            continue
        t = Table(title=f"{title} (all pairs)", title_justify="left")
        for col in ("type", "items", "exact F1", "relaxed F1"):
            t.add_column(col, justify="left" if col == "type" else "right")
        for name, c in sorted(table.items(), key=lambda kv: (kv[1]["f1_exact"] if kv[1]["f1_exact"] is not None else 2, kv[0])):
            t.add_row(name, str(c["a"] + c["b"]), _f(c["f1_exact"]), _f(c["f1_relaxed"]))
        console.print(t)

    names = report["matrix"]["names"]
    if len(names) > 2:
        t = Table(title="pairwise F1, argument tier, exact", title_justify="left")
        t.add_column("")
        for n in names:
            t.add_column(n, justify="right")
        for n, row in zip(names, report["matrix"]["f1"]["argument"]["exact"]):
            t.add_row(n, *map(_f, row))
        console.print(t)

    d = report["disagreements"]
    console.print(f"[bold]{d['instructions']}[/] instructions with a disagreement"
                  + (f"; the first {min(show, len(d['shown']))}, most serious first:" if d["shown"] and show else ""))
    for entry in d["shown"][:show]:
        diff = ", ".join(f"{k} {v}" for k, v in entry["differences"].items() if v)
        console.print(f"[bold]{entry['id']}[/] ({diff}): {entry['text']}", soft_wrap=True)
        for v in entry["versions"]:
            console.print(f"  [cyan]{v['name']}[/] {v['file']}:{v['line']} [dim]{v['status']}[/]  {v['tasks']}",
                          soft_wrap=True)
            for item in v["only_here"]:
                console.print(f"      only here: [dim]{item['tier']}[/] {item['item']}", soft_wrap=True)
    if report["token_mismatches"]:
        console.print(f"[yellow]{len(report['token_mismatches'])} instructions have different texts in different "
                      "corpora and were not compared[/], e.g. " + report["token_mismatches"][0]["id"])


def plot(report: dict, path: Path | str) -> None:
    """One PNG: the pairwise exact-F1 matrix of each tier (top), the per-type F1 of all pairs (bottom)."""
    require("plot", "tage agree --png")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = report["matrix"]["names"]
    fig = plt.figure(figsize=(16, 9), dpi=100, layout="constrained")
    grid = fig.add_gridspec(2, len(TIERS), height_ratios=[1, 1.2])
    for k, tier in enumerate(TIERS):
        ax = fig.add_subplot(grid[0, k])
        m = [[float("nan") if x is None else x for x in row] for row in report["matrix"]["f1"][tier]["exact"]]
        im = ax.imshow(m, vmin=0, vmax=1, cmap="viridis")
        ax.set_xticks(range(len(names)), names, rotation=45, ha="right")
        ax.set_yticks(range(len(names)), names)
        for i, row in enumerate(m):
            for j, x in enumerate(row):
                if x == x:
                    ax.text(j, i, f"{x:.2f}", ha="center", va="center", color="white" if x < 0.6 else "black", fontsize=8)
        ax.set_title(f"{tier} F1 (exact)")
    fig.colorbar(im, ax=fig.axes[len(TIERS) - 1], fraction=0.046)
    for k, (key, title) in enumerate((("per_task_type", "task F1 by task type"),
                                      ("per_argument_type", "argument F1 by argument type"))):
        ax = fig.add_subplot(grid[1, 2 * k:2 * k + 2])
        table = report["overall"][key]
        types = sorted(table)
        xs = range(len(types))
        for offset, mode in ((-0.2, "exact"), (0.2, "relaxed")):
            ax.bar([x + offset for x in xs], [table[t][f"f1_{mode}"] or 0.0 for t in types], 0.4, label=mode)
        ax.set_xticks(list(xs), types, rotation=60, ha="right", fontsize=8)
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{title} (all pairs)")
        ax.legend(loc="lower right")
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", metadata={"Software": None})
    plt.close(fig)
