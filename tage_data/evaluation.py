"""``tage evaluate``'s library side: read gold and predictions, align them, score, and show the result.

Gold and predictions each come in any format the validator reads (:mod:`tage_data.reading`): a canonical
corpus folder or ``.jsonl`` file, a release CSV or a release folder (``data/*.csv``).

Canonical predictions are aligned by id when their ids are exactly the gold ids, else by order; release CSV
predictions are aligned by order and their ``seq2seq_output`` column is scored, read tolerantly (a seq2seq
model writes only that column). With ``split``, predictions that carry that split (a canonical split, or the
name of a release CSV) are narrowed to it as gold is. Either way there must be one prediction per gold
instruction, for the same words.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator, Sequence
from pathlib import Path

from .codecs.release_csv import ReleaseRow, read_release_csv
from .corpus import Record
from .errors import InputError
from .inventory import DEFAULT_VOCABULARY
from .model import Instruction
from .scoring import NONE, Row, Scores, grounding_error, row_from_instruction, row_from_seq2seq, score_inventory_rows
from .reading import iter_instruction_records, sources


# -- reading ---------------------------------------------------------------------------------------------
def _release_rows(csvs: list[Path]) -> Iterator[tuple[ReleaseRow, str]]:
    for csv in csvs:
        for row in read_release_csv(csv):
            yield row, csv.stem


def _narrow(items: list, split_of, split: str | None) -> list:
    """Only the items of ``split``, where any item carries it; else all (a file of predictions named otherwise)."""
    if split is None or not any(split_of(x) == split for x in items):
        return items
    return [x for x in items if split_of(x) == split]


def load_gold(path: Path | str, split: str | None = None, vocabulary: str | None = None) -> list[Instruction]:
    """The gold instructions at ``path`` (of ``split``); with ``vocabulary``, gold that has grounding layers
    must have one for it."""
    records = list(iter_instruction_records(path))
    gold = [r.instruction for r in records if split is None or r.instruction.split == split]
    if not gold:
        splits = sorted({str(r.instruction.split) for r in records})
        raise InputError(f"no gold instructions{f' of split {split!r}' if split else ''}", file=str(path),
                         fix=f"check --split (the splits here: {', '.join(splits)})" if splits else None)
    layers = {g.vocabulary for ins in gold for g in ins.grounding}
    if vocabulary and layers and not any(ins.layer(vocabulary) for ins in gold):
        raise InputError(f"gold has no grounding layer for {vocabulary!r}", file=str(path),
                         fix=f"pass --vocabulary with one of its layers: {', '.join(sorted(layers))}")
    return gold


def _same_words(a: Sequence[str], b: Sequence[str]) -> bool:
    return [t.lower() for t in a] == [t.lower() for t in b]


def _count_error(n: int, gold: Sequence[Instruction], path: Path | str, how: str) -> InputError:
    return InputError(f"{n} predictions for {len(gold)} gold instructions", file=str(path),
                      fix=f"give exactly one prediction per gold instruction, {how}")


def prediction_rows(gold: Sequence[Instruction], pred_path: Path | str, vocabulary: str = DEFAULT_VOCABULARY,
                    split: str | None = None) -> list[Row]:
    """The scorer's rows of the predictions at ``pred_path``, aligned with ``gold``."""
    csvs, _ = sources(pred_path)
    if csvs:
        rows = _narrow(list(_release_rows(csvs)), lambda x: x[1], split)
        if len(rows) != len(gold):
            raise _count_error(len(rows), gold, pred_path, "in gold order")
        out = []
        for g, (r, _) in zip(gold, rows):
            if not _same_words(r.input.split(), g.tokens):
                raise InputError(f"prediction row {r.index + 1} is for a different text than gold {g.id}",
                                 file=str(r.file), line=r.line, fix="keep the gold order in the prediction file")
            out.append(row_from_seq2seq(r.seq2seq_output, g.id))
        return out

    records = _narrow(list(iter_instruction_records(pred_path)), lambda r: r.instruction.split, split)
    if len(records) != len(gold):
        raise _count_error(len(records), gold, pred_path, "with gold ids or in gold order")
    by_id: dict[str, Record] = {}
    for rec in records:
        if rec.instruction.id in by_id:
            raise InputError(f"prediction id {rec.instruction.id!r} occurs twice", file=str(rec.file), line=rec.line,
                             fix="give each prediction the id of its gold instruction, once")
        by_id[rec.instruction.id] = rec
    aligned = [by_id[g.id] for g in gold] if set(by_id) == {g.id for g in gold} else records  # by id, else by order
    out = []
    for g, rec in zip(gold, aligned):
        if not _same_words(rec.instruction.tokens, g.tokens):
            raise InputError(f"prediction {rec.instruction.id} has other tokens than gold {g.id}",
                             file=str(rec.file), line=rec.line, fix="predict for the gold texts, in gold order or with gold ids")
        out.append(row_from_instruction(rec.instruction, vocabulary))
    return out


def evaluate_rows(gold: Sequence[Instruction], pred: Sequence[Row], vocabulary: str = DEFAULT_VOCABULARY) -> Scores:
    return score_inventory_rows([row_from_instruction(g, vocabulary) for g in gold], pred)


def evaluate_files(gold_path: Path | str, pred_path: Path | str, split: str | None = None,
                   vocabulary: str = DEFAULT_VOCABULARY) -> Scores:
    """Score the predictions at ``pred_path`` against the gold at ``gold_path``, both in any format."""
    gold = load_gold(gold_path, split, vocabulary)
    return evaluate_rows(gold, prediction_rows(gold, pred_path, vocabulary, split), vocabulary)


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
    _render_grounding(scores, console)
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


def _render_grounding(scores: Scores, console, top: int = 5) -> None:
    """Why "with grounding" scores lower: the grounding of the arguments that hit without it."""
    from rich.table import Table

    g = scores.grounding_summary()
    n = g["hit_without_grounding"]
    if not n or g["right"] == n:
        return
    t = Table(title=f"grounding of the {n} arguments hit without grounding", title_justify="left")
    for c in ("", "arguments", "share", "most frequent (gold -> predicted: count)"):
        t.add_column(c, justify="right" if c in ("arguments", "share") else "left")
    labels = {"right": "gold grounding", "missed": "missed (unk, gold names a class)",
              "spurious": "spurious (a class, gold unk)", "wrong_class": "another class"}
    pairs: dict[str, Counter] = {kind: Counter() for kind in labels}
    for (_, gold, pred), count in scores.grounding.items():
        pairs[grounding_error(gold, pred)][(gold, pred)] += count
    for kind, label in labels.items():
        shown = sorted(pairs[kind].items(), key=lambda x: (-x[1], x[0]))[:top] if kind != "right" else []
        t.add_row(label, str(g[kind]), f"{g[kind] / n:.1%}",
                  ", ".join(f"{gold} -> {pred}: {count}" for (gold, pred), count in shown))
    console.print(t)


def confusion_matrix(scores: Scores) -> tuple[list[str], list[list[int]]]:
    names = sorted({g for g, _ in scores.confusion} | {p for _, p in scores.confusion} - {NONE})
    names = [n for n in names if n != NONE] + [NONE]
    index = {n: i for i, n in enumerate(names)}
    matrix = [[0] * len(names) for _ in names]
    for (g, p), n in scores.confusion.items():
        matrix[index[g]][index[p]] += n
    return names, matrix


def confusion_png(scores: Scores, path: Path | str) -> None:
    """The task-type confusion matrix as a PNG (needs the ``plot`` extra), written atomically."""
    from .extras import require

    require("plot", "the confusion-matrix PNG")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .atomic import atomic_write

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
