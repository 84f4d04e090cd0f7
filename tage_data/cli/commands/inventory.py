from __future__ import annotations

from typing import Annotated

import typer

from .. import msg
from ..app import app


@app.command()
def inventory(
    kind: Annotated[str, typer.Option(help="task, argument, modifier or vocabulary.")] = "task",
    vocabulary: Annotated[str, typer.Option(help="With --kind vocabulary: which one.")] = "tage-release@1",
) -> None:
    """List the inventories: task, argument and modifier types, or a detector vocabulary's classes."""
    from rich.table import Table

    from ...inventory import load_inventory, load_vocabulary

    inv = load_inventory()
    t = Table()
    if kind == "vocabulary":
        v = load_vocabulary(vocabulary)
        t.title = f"{v.key}: {len(v.classes)} classes (+ {v.unknown!r})"
        t.add_column("class")
        t.add_column("lexicon")
        for c in v.classes:
            t.add_row(c.name, ", ".join(c.lexicon))
    elif kind in ("task", "argument", "modifier"):
        names = {"task": inv.task_types, "argument": inv.argument_types, "modifier": inv.modifier_types}[kind]
        t.add_column(f"{kind} type")
        t.add_column("description")
        if kind == "task":
            t.add_column("usual arguments")
        for n in names:
            row = [n, inv.descriptions.get(n, "")]
            if kind == "task":
                row.append(", ".join(sorted(inv.usual_arguments.get(n, ()))))
            t.add_row(*row)
    else:
        msg.fail(f"unknown --kind {kind!r}", fix="use task, argument, modifier or vocabulary")
    msg.console.print(t)
