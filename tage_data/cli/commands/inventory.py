from __future__ import annotations

from enum import Enum
from typing import Annotated

import typer

from ...inventory import DEFAULT_VOCABULARY, load_inventory, load_vocabulary
from .. import msg
from ..app import app
from ..options import vocabulary_option


class Kind(str, Enum):
    """What to list."""

    task = "task"
    argument = "argument"
    modifier = "modifier"
    vocabulary = "vocabulary"


@app.command()
def inventory(
    kind: Annotated[Kind, typer.Option(help="Which inventory: task, argument or modifier types, or a detector "
                                            "vocabulary's classes.")] = Kind.task,
    vocabulary: Annotated[str, vocabulary_option("With --kind vocabulary: which one (name or name@version).")]
    = DEFAULT_VOCABULARY,
) -> None:
    """List the inventories: task, argument and modifier types, or a detector vocabulary's classes."""
    from rich.table import Table

    inv = load_inventory()
    t = Table()
    if kind is Kind.vocabulary:
        v = load_vocabulary(vocabulary)
        t.title = f"{v.key}: {len(v.classes)} classes (+ {v.unknown!r})"
        t.add_column("class")
        t.add_column("lexicon")
        for c in v.classes:
            t.add_row(c.name, ", ".join(c.lexicon))
    else:
        names = {Kind.task: inv.task_types, Kind.argument: inv.argument_types, Kind.modifier: inv.modifier_types}[kind]
        t.add_column(f"{kind.value} type")
        t.add_column("description")
        if kind is Kind.task:
            t.add_column("usual arguments")
        for n in names:
            row = [n, inv.descriptions.get(n, "")]
            if kind is Kind.task:
                row.append(", ".join(sorted(inv.usual_arguments.get(n, ()))))
            t.add_row(*row)
    msg.console.print(t)
