"""``tage predict``: parse instructions with a trained model; print a tree, JSON, or canonical JSON Lines."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from tage_data.cli import msg
from tage_data.cli.app import app
from tage_data.extras import require


@app.command()
def predict(
    texts: Annotated[list[str] | None, typer.Argument(help="Instructions to parse.")] = None,
    model: Annotated[Path, typer.Option("--model", "-m", help="A trained model folder (e.g. runs/tage/best).")] = Path("runs/tage/best"),
    file: Annotated[Path | None, typer.Option("--file", "-f", help="A text file, one instruction a line.")] = None,
    format: Annotated[str, typer.Option("--format", help="tree, json (one object per instruction) or jsonl (canonical).")] = "tree",
    output: Annotated[Path | None, typer.Option("--output", "-o", help="Write canonical JSON Lines here (atomically).")] = None,
    threads: Annotated[int, typer.Option(help="CPU threads (0: torch's default, one per core).")] = 0,
    precision: Annotated[str, typer.Option(help="Encoder precision: auto (bfloat16 where the CPU has it natively), float32 or bfloat16.")] = "auto",
) -> None:
    """Print the tasks, arguments and grounding the model finds. Modifiers are not predicted."""
    if format not in ("tree", "json", "jsonl"):
        msg.fail(f"unknown --format {format!r}", fix="use tree, json or jsonl")
    items = list(texts or [])
    if file is not None:
        try:
            lines = file.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as e:
            msg.fail(f"cannot read: {e}", where=str(file))
        items += [ln for ln in lines if ln.strip()]
    if not items:
        msg.fail("nothing to parse", fix='give instructions as arguments, or --file FILE')

    require("model", "tage predict")
    from tage_data.corpus import dump_instruction, write_jsonl
    from tage_model.predict import Parser

    preds = Parser.from_pretrained(model, threads=threads, precision=precision).parse_many(items)
    if output is not None:
        write_jsonl(output, preds)
        msg.good(f"{len(preds)} instructions written to {output}")
        return
    for ins in preds:
        if format == "jsonl":
            sys.stdout.write(dump_instruction(ins) + "\n")
        elif format == "json":
            sys.stdout.write(json.dumps(_as_json(ins), ensure_ascii=False) + "\n")
        else:
            msg.console.print(_tree(ins))


def _as_json(ins) -> dict:
    from tage_data.grounding import grounding_of

    layer = ins.grounding[0] if ins.grounding else None
    return {"text": ins.text, "tasks": [
        {"type": t.type, "phrase": ins.phrase(t.span), "span": [t.span.start, t.span.end],
         "arguments": [{"type": a.type, "phrase": ins.phrase(a.span), "span": [a.span.start, a.span.end],
                        "grounding": grounding_of(layer, a.span)} for a in t.arguments]}
        for t in ins.tasks]}


def _tree(ins):
    from rich.markup import escape
    from rich.tree import Tree

    d = _as_json(ins)
    root = Tree(f"[bold]{escape(ins.text)}[/]")
    if not d["tasks"]:
        root.add("[dim](no task found)[/]")
    for t in d["tasks"]:
        node = root.add(f"[cyan]{t['type']}[/] {escape(t['phrase'])!r}")
        for a in t["arguments"]:
            node.add(f"[green]{a['type']}[/] {escape(a['phrase'])!r} [dim]→ {a['grounding']}[/]")
    return root
