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
    format: Annotated[str, typer.Option("--format", help="tree, json (one object per instruction, with confidence scores) or jsonl (canonical).")] = "tree",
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

    parser = Parser.from_pretrained(model, threads=threads, precision=precision)
    if output is not None or format == "jsonl" or parser.cfg.model.kind != "tage":  # the baseline has no scores
        scored = [(ins, None) for ins in parser.parse_many(items)]
    else:
        scored = parser.parse_scored(items)
    if output is not None:
        write_jsonl(output, [ins for ins, _ in scored])
        msg.good(f"{len(scored)} instructions written to {output}")
        return
    for ins, layer in scored:
        if format == "jsonl":
            sys.stdout.write(dump_instruction(ins) + "\n")
        elif format == "json":
            sys.stdout.write(json.dumps(_as_json(ins, layer), ensure_ascii=False) + "\n")
        else:
            msg.console.print(_tree(ins, layer))


def _as_json(ins, layer=None) -> dict:
    """One instruction as JSON; with its suggestion layer, every task, argument and grounding chunk has its
    ``score`` and the instruction its ``confidence`` (the lowest score), ``calibrated`` saying whether the
    scores went through the model's fitted temperatures."""
    from tage_data.grounding import grounding_of

    grounding = ins.grounding[0] if ins.grounding else None
    scored = layer.tasks if layer is not None else [None] * len(ins.tasks)  # the same elements, in order

    def element(x, suggested) -> dict:
        d = {"type": x.type, "phrase": ins.phrase(x.span), "span": [x.span.start, x.span.end]}
        return d if suggested is None else {**d, "score": suggested.score}

    tasks = [{**element(t, st), "arguments": [
        {**element(a, sa), "grounding": grounding_of(grounding, a.span)}
        for a, sa in zip(t.arguments, st.arguments if st is not None else [None] * len(t.arguments))]}
        for t, st in zip(ins.tasks, scored)]
    out = {"text": ins.text, "tasks": tasks}
    if layer is None:
        return out
    out["chunks"] = [{"label": c.label, "phrase": ins.phrase(c.span), "span": [c.span.start, c.span.end],
                      "score": c.score} for c in layer.chunks]
    out["confidence"] = layer.score
    out["calibrated"] = layer.model.calibrated
    return out


def _tree(ins, layer=None):
    from rich.markup import escape
    from rich.tree import Tree

    d = _as_json(ins, layer)

    def score(x: dict) -> str:
        return f" [dim]{x['score']:.2f}[/]" if "score" in x else ""

    def chunk_score(a: dict) -> str:
        """The grounding's own score: the chunk's, which the instruction's confidence may be (the lowest)."""
        start, end = a["span"]
        for c in d.get("chunks", ()):
            if c["label"] == a["grounding"] and start <= c["span"][0] and c["span"][1] <= end:
                return score(c)
        return ""

    head = f"[bold]{escape(ins.text)}[/]"
    if "confidence" in d:
        head += f" [dim](confidence {d['confidence']:.2f}{'' if d['calibrated'] else ', not calibrated'})[/]"
    root = Tree(head)
    if not d["tasks"]:
        root.add("[dim](no task found)[/]")
    for t in d["tasks"]:
        node = root.add(f"[cyan]{t['type']}[/] {escape(t['phrase'])!r}{score(t)}")
        for a in t["arguments"]:
            node.add(f"[green]{a['type']}[/] {escape(a['phrase'])!r}{score(a)} [dim]→ {a['grounding']}[/]"
                     f"{chunk_score(a)}")
    return root
