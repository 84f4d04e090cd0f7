from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import app


@app.command()
def stats(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
    reference: Annotated[str | None, typer.Option(help="Compare with this recipe's published tables "
                                                  "(default: the recipe named like the corpus, if any).")] = None,
) -> None:
    """Per-split statistics: instructions, single/multi-task, task/argument/modifier types, grounding labels,
    tokens and tasks per instruction; and where the corpus differs from its published tables."""
    from ...corpus import iter_instructions, load_manifest_or_none
    from ...recipes import load_recipe, recipe_paths
    from ...stats import compare_with_reference, compute_stats

    result = compute_stats(iter_instructions(corpus))
    manifest = load_manifest_or_none(corpus)
    name = reference or (manifest.name if manifest else None)
    ref = None
    if name and (reference or name in {p.stem for p in recipe_paths()}):
        ref = load_recipe(name).reference_statistics or None
    comparison = None
    if ref:
        checked, diffs = compare_with_reference(result, ref)
        comparison = {"reference": name, "source": ref.get("source", ""), "figures_checked": checked,
                      "differences": [d.__dict__ for d in diffs]}
    if as_json:
        out = {"splits": {s: st.as_dict() for s, st in result.items()}}
        if comparison:
            out["reference_comparison"] = comparison
        msg.console.print_json(json.dumps(out))
        return
    _print_tables(result)
    if comparison:
        if comparison["differences"]:
            msg.warn(f"differs from {comparison['source']} in {len(comparison['differences'])} of "
                     f"{comparison['figures_checked']} figures:")
            for d in compare_with_reference(result, ref)[1]:
                msg.warn(f"  {d}")
        else:
            msg.good(f"all {comparison['figures_checked']} figures of {comparison['source']} reproduced exactly")


def _print_tables(result) -> None:
    from rich.table import Table

    splits = [s for s in result if s != "all"] + ["all"]
    overview = Table(title="instructions", title_justify="left")
    overview.add_column("")
    for s in splits:
        overview.add_column(s, justify="right")
    rows = [
        ("instructions", lambda x: x.instructions), ("single-task", lambda x: x.single_task),
        ("multi-task", lambda x: x.multi_task), ("tasks", lambda x: x.tasks), ("arguments", lambda x: x.arguments),
        ("modifiers", lambda x: x.modifiers), ("tokens / instruction (mean)", lambda x: f"{x.mean_tokens:.2f}"),
        ("tokens / instruction (max)", lambda x: x.max_tokens), ("tasks / instruction (mean)", lambda x: f"{x.mean_tasks:.2f}"),
        ("tasks / instruction (max)", lambda x: x.max_tasks), ("arguments / task (max)", lambda x: x.max_arguments),
    ]
    for label, get in rows:
        overview.add_row(label, *(str(get(result[s])) for s in splits))
    msg.console.print(overview)
    for title, attr in (("task types", "task_types"), ("argument types", "argument_types"),
                        ("modifier types", "modifier_types"), ("grounding labels", "grounding_labels"),
                        ("status", "status")):
        keys = sorted(getattr(result["all"], attr))
        if not keys:
            continue
        t = Table(title=title, title_justify="left")
        t.add_column("")
        for s in splits:
            t.add_column(s, justify="right")
        for k in keys:
            t.add_row(k, *(str(getattr(result[s], attr).get(k, 0)) for s in splits))
        msg.console.print(t)
