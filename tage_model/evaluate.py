"""``tage evaluate``: read gold and predictions, align them, score, and show the result (no torch here).

Predictions are a canonical corpus / ``.jsonl`` (aligned by id when every id is a gold id, else by order)
or a release CSV (aligned by order; its ``seq2seq_output`` column is scored, read tolerantly). Either way
the number of predictions must equal the number of gold instructions.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from tage_data.corpus import iter_records
from tage_data.errors import InputError
from tage_data.inventory import load_inventory
from tage_data.model import Instruction

from .scoring import NONE, Row, Scores, row_from_instruction, row_from_seq2seq, score_rows


def load_gold(path: Path | str, split: str | None = None) -> list[Instruction]:
    gold = [r.instruction for r in iter_records(path) if split is None or r.instruction.split == split]
    if not gold:
        raise InputError(f"no gold instructions{f' of split {split!r}' if split else ''}", file=str(path),
                         fix="check --split (the splits are the .jsonl names of the corpus folder)")
    return gold


def _same_words(a: Sequence[str], b: Sequence[str]) -> bool:
    return [t.lower() for t in a] == [t.lower() for t in b]


def prediction_rows(gold: Sequence[Instruction], pred_path: Path | str, vocabulary: str) -> list[Row]:
    pred_path = Path(pred_path)
    if pred_path.suffix.lower() == ".csv":
        from tage_data.codecs.release_csv import read_release_csv

        rows = list(read_release_csv(pred_path))
        if len(rows) != len(gold):
            raise InputError(f"{len(rows)} predictions for {len(gold)} gold instructions", file=str(pred_path),
                             fix="give exactly one prediction row per gold instruction, in gold order")
        out = []
        for g, r in zip(gold, rows):
            if not _same_words(r.input.split(), g.tokens):
                raise InputError(f"prediction row {r.index + 1} is for a different text than gold {g.id}",
                                 file=str(pred_path), line=r.line, fix="keep the gold order in the prediction file")
            out.append(row_from_seq2seq(r.seq2seq_output, g.id))
        return out

    records = list(iter_records(pred_path))
    if len(records) != len(gold):
        raise InputError(f"{len(records)} predictions for {len(gold)} gold instructions", file=str(pred_path),
                         fix="give exactly one prediction per gold instruction")
    by_id: dict[str, object] = {}
    for rec in records:
        if rec.instruction.id in by_id:
            raise InputError(f"prediction id {rec.instruction.id!r} occurs twice", file=str(rec.file), line=rec.line)
        by_id[rec.instruction.id] = rec
    gold_ids = {g.id for g in gold}
    aligned = [by_id[g.id] for g in gold] if set(by_id) == gold_ids else records  # by id, else by order
    out = []
    for g, rec in zip(gold, aligned):
        if not _same_words(rec.instruction.tokens, g.tokens):
            raise InputError(f"prediction {rec.instruction.id} has other tokens than gold {g.id}",
                             file=str(rec.file), line=rec.line, fix="predict for the gold texts, in gold order or with gold ids")
        out.append(row_from_instruction(rec.instruction, vocabulary))
    return out


def evaluate_rows(gold: Sequence[Instruction], pred: Sequence[Row], vocabulary: str) -> Scores:
    inv = load_inventory()
    return score_rows([row_from_instruction(g, vocabulary) for g in gold], pred, inv.task_types, inv.argument_types)


def evaluate_files(gold_path, pred_path, split: str | None = None, vocabulary: str = "tage-release@1") -> Scores:
    gold = load_gold(gold_path, split)
    return evaluate_rows(gold, prediction_rows(gold, pred_path, vocabulary), vocabulary)


# -- showing -----------------------------------------------------------------------------------------------
def render(scores: Scores, console, per_type: bool = True, confusion: bool = True) -> None:
    from rich.table import Table

    d = scores.as_dict()
    t = Table(title=f"strict F1 (the paper's metric) on {d['instructions']} instructions", title_justify="left")
    for c in ("", "precision", "recall", "F1", "hits", "predicted", "gold"):
        t.add_column(c, justify="right" if c else "left")
    for name, key in (("without grounding", "strict"), ("with grounding", "strict_grounded")):
        x = d[key]
        t.add_row(name, f"{x['precision']:.4f}", f"{x['recall']:.4f}", f"[bold]{x['f1']:.4f}[/]",
                  str(x["tp"]), str(x["pred"]), str(x["gold"]))
    if "span_exact" in d:
        for name, key in (("span-exact: tasks", "tasks"), ("span-exact: tasks + arguments", "tasks_and_arguments"),
                          ("span-exact: + grounding", "tasks_and_arguments_grounded")):
            x = d["span_exact"][key]
            t.add_row(name, f"{x['precision']:.4f}", f"{x['recall']:.4f}", f"{x['f1']:.4f}",
                      str(x["tp"]), str(x["pred"]), str(x["gold"]))
    console.print(t)
    if per_type:
        for title, key in (("per task type (arguments inside tasks of the type); +g: with grounding", "per_task_type"),
                           ("per argument type; +g: with grounding", "per_argument_type")):
            pt = Table(title=title, title_justify="left")
            for c in ("type", "P", "R", "F1", "P+g", "R+g", "F1+g", "gold"):
                if c == "type":
                    pt.add_column(c, max_width=20, no_wrap=True, overflow="ellipsis")
                else:
                    pt.add_column(c, justify="right", min_width=5, no_wrap=True)
            for name, v in d[key].items():
                x, y = v["without_grounding"], v["with_grounding"]
                pt.add_row(name, f"{x['precision']:.3f}", f"{x['recall']:.3f}", f"{x['f1']:.3f}",
                           f"{y['precision']:.3f}", f"{y['recall']:.3f}", f"{y['f1']:.3f}", str(x["gold"]))
            console.print(pt)
    if confusion:
        # The full matrix has 17 columns: it is in the JSON report and the PNG; here, per gold type the share
        # predicted right and the most frequent confusions.
        ct = Table(title=f"task types ({NONE}: missed or spurious task); full matrix: --json or --confusion-png",
                   title_justify="left")
        for c in ("gold type", "right", "of", "most frequent confusions (predicted: count)"):
            ct.add_column(c, justify="right" if c in ("right", "of") else "left", no_wrap=c != "most frequent confusions (predicted: count)")
        by_gold: dict[str, dict[str, int]] = {}
        for (g, p), n in scores.confusion.items():
            by_gold.setdefault(g, {})[p] = n
        for g in sorted(by_gold, key=lambda k: (k == NONE, k)):
            row = by_gold[g]
            wrong = sorted(((n, p) for p, n in row.items() if p != g), reverse=True)[:3]
            ct.add_row(g, str(row.get(g, 0)), str(sum(row.values())), ", ".join(f"{p}: {n}" for n, p in wrong))
        console.print(ct)


def confusion_matrix(scores: Scores) -> tuple[list[str], list[list[int]]]:
    names = sorted({g for g, _ in scores.confusion} | {p for _, p in scores.confusion} - {NONE})
    names = [n for n in names if n != NONE] + [NONE]
    index = {n: i for i, n in enumerate(names)}
    matrix = [[0] * len(names) for _ in names]
    for (g, p), n in scores.confusion.items():
        matrix[index[g]][index[p]] += n
    return names, matrix


def confusion_png(scores: Scores, path: Path | str) -> None:
    """The task-type confusion matrix as a PNG (needs matplotlib), written atomically."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("--confusion-png needs matplotlib", fix="pip install 'tage[plot]'") from None
    from tage_data.atomic import atomic_write

    names, matrix = confusion_matrix(scores)
    fig, ax = plt.subplots(figsize=(1 + 0.45 * len(names), 1 + 0.45 * len(names)))
    ax.imshow(matrix, cmap="Blues")
    ax.set_xticks(range(len(names)), names, rotation=90, fontsize=7)
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set_xlabel("predicted")
    ax.set_ylabel("gold")
    for i, row in enumerate(matrix):
        for j, n in enumerate(row):
            if n:
                ax.text(j, i, str(n), ha="center", va="center", fontsize=6)
    fig.tight_layout()
    with atomic_write(path, mode="wb") as f:
        fig.savefig(f, format="png", dpi=150)
    plt.close(fig)
