"""The human parts of the model-in-the-loop walk-through (docs/loop.md), simulated on an annotated corpus.

    .venv/bin/python benchmarks/loop_simulation.py queue CORPUS OUT --seed-done 40 [--split train]
    .venv/bin/python benchmarks/loop_simulation.py annotate QUEUE GOLD OUT --take 30 [--order confidence|random]
    .venv/bin/python benchmarks/loop_simulation.py report QUEUE GOLD

``queue`` turns CORPUS (fully annotated, e.g. corpora/household/corpus) into a queue: of the split, the first
``--seed-done`` instructions stay ``done``, the others become ``todo`` with their tasks and grounding removed;
the other splits stay as they are. The removed annotation is kept as gold in ``OUT.gold.jsonl`` beside OUT.

``annotate`` plays the annotator on a pre-annotated queue: it takes the ``--take`` todo instructions with the
lowest suggestion score (``--order random``: a seeded random choice instead), gives them their gold annotation
and marks them ``done`` (the suggestion layer stays, as it does in the annotator). The real keys (accept all,
accept one, reject) come with the annotator.

``report`` says how good the suggestions of the todo instructions are against gold: how many are right as a
whole when all of them are accepted (``accept_all`` gives exactly the gold tasks and grounding, modifiers
aside), and the same for the lowest- and highest-scored halves.
"""

from __future__ import annotations

import argparse
import random
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _gold_path(out: Path) -> Path:
    return out.parent / f"{out.name}.gold.jsonl"


def make_queue(corpus: Path, out: Path, seed_done: int, split: str) -> None:
    from tage_data.corpus import read_instructions, read_manifest, write_corpus, write_jsonl
    from tage_data.model import Status

    items, gold = [], []
    seen = 0
    for ins in read_instructions(corpus):
        if ins.split == split:
            seen += 1
            if seen > seed_done:
                gold.append(ins)
                ins = ins.model_copy(update={"tasks": (), "grounding": (), "status": Status.todo})
        items.append(ins)
    m = read_manifest(corpus)
    write_corpus(out, items, name=f"{m.name}-queue", license=m.license, citation=m.citation)
    write_jsonl(_gold_path(out), gold)
    print(f"{out}: {seed_done} {split} instructions done, {len(gold)} todo; their gold in {_gold_path(out)}")


def _strip_modifiers(ins):
    return ins.model_copy(update={"tasks": tuple(t.model_copy(update={"arguments": tuple(
        a.model_copy(update={"modifiers": ()}) for a in t.arguments)}) for t in ins.tasks)})


def _right(ins, gold) -> bool:
    from tage_data.suggestions import accept_all

    layer = ins.suggestions
    if layer is None:
        return False
    got = accept_all(ins)
    g = _strip_modifiers(gold)
    return got.tasks == g.tasks and got.layer(layer.vocabulary) == g.layer(layer.vocabulary)


def annotate(queue: Path, gold_file: Path, out: Path, take: int, order: str, seed: int) -> None:
    from tage_data.corpus import read_instructions, read_manifest, write_corpus
    from tage_data.model import Status
    from tage_data.corpus import iter_records
    from tage_data.suggestions import with_suggestions

    gold = {g.id: g for g in read_instructions(gold_file)}
    items = [r.instruction for r in iter_records(queue)]
    todo = [i for i, ins in enumerate(items) if ins.status is Status.todo and ins.id in gold]
    if order == "confidence":
        todo.sort(key=lambda i: (items[i].suggestions.score if items[i].suggestions else 0.0, i))
    else:
        random.Random(seed).shuffle(todo)
    chosen = todo[:take]
    right = sum(_right(items[i], gold[items[i].id]) for i in chosen)
    scores = [items[i].suggestions.score for i in chosen if items[i].suggestions]
    for i in chosen:
        g = gold[items[i].id]
        done = items[i].model_copy(update={"tasks": g.tasks, "grounding": g.grounding, "status": Status.done,
                                           "annotator": "simulated"})
        items[i] = with_suggestions(done, items[i].suggestions)
    m = read_manifest(queue)
    write_corpus(out, items, name=m.name, license=m.license, citation=m.citation)
    print(f"{out}: annotated the {len(chosen)} todo instructions of {'lowest score' if order == 'confidence' else 'a random draw'} "
          f"(scores {min(scores):.3f}-{max(scores):.3f}); accepting all suggestions would have been right for {right}")


def _elements(todo, gold) -> dict[str, list[tuple[float, bool]]]:
    """(score, right) of every suggested task, argument and chunk (right as tage_model/calibration.py says)."""
    from tage_data.grounding import chunks

    out: dict[str, list[tuple[float, bool]]] = {"tasks": [], "arguments": [], "chunks": []}
    for ins in todo:
        layer, g = ins.suggestions, gold[ins.id]
        if layer is None:
            continue
        tasks = {}
        for t in g.tasks:
            tasks.setdefault((t.span, t.type), set()).update((a.span, a.type) for a in t.arguments)
        for t in layer.tasks:
            args = tasks.get((t.span, t.type))
            out["tasks"].append((t.score, args is not None))
            out["arguments"] += [(a.score, args is not None and (a.span, a.type) in args) for a in t.arguments]
        grounding = g.layer(layer.vocabulary) if layer.vocabulary else None
        right = {(c.span, c.label) for c in chunks(grounding.tags)} if grounding else set()
        out["chunks"] += [(c.score, (c.span, c.label) in right) for c in layer.chunks]
    return out


def report(queue: Path, gold_file: Path) -> None:
    from tage_data.corpus import read_instructions
    from tage_data.model import Status
    from tage_data.corpus import iter_records

    gold = {g.id: g for g in read_instructions(gold_file)}
    todo = [r.instruction for r in iter_records(queue)
            if r.instruction.status is Status.todo and r.instruction.id in gold]
    todo.sort(key=lambda ins: ins.suggestions.score if ins.suggestions else 0.0)
    for kind, pairs in _elements(todo, gold).items():
        if pairs:
            right = sum(ok for _, ok in pairs)
            print(f"suggested {kind}: {len(pairs)}, right {right} ({right / len(pairs):.0%}), "
                  f"mean score {sum(sc for sc, _ in pairs) / len(pairs):.3f}")
    half = len(todo) // 2
    for name, part in (("all", todo), ("lowest-scored half", todo[:half]), ("highest-scored half", todo[half:])):
        right = sum(_right(ins, gold[ins.id]) for ins in part)
        mean = sum(i.suggestions.score for i in part) / len(part) if part else 0.0
        print(f"{name}: {len(part)} todo instructions, mean score {mean:.3f}; "
              f"accept-all right for {right} ({right / len(part):.0%})" if part else f"{name}: none")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="step", required=True)
    q = sub.add_parser("queue")
    q.add_argument("corpus", type=Path)
    q.add_argument("out", type=Path)
    q.add_argument("--seed-done", type=int, default=40)
    q.add_argument("--split", default="train")
    a = sub.add_parser("annotate")
    a.add_argument("queue", type=Path)
    a.add_argument("gold", type=Path)
    a.add_argument("out", type=Path)
    a.add_argument("--take", type=int, default=30)
    a.add_argument("--order", choices=("confidence", "random"), default="confidence")
    a.add_argument("--seed", type=int, default=0)
    r = sub.add_parser("report")
    r.add_argument("queue", type=Path)
    r.add_argument("gold", type=Path)
    args = ap.parse_args(argv)
    if args.step == "queue":
        make_queue(args.corpus, args.out, args.seed_done, args.split)
    elif args.step == "annotate":
        annotate(args.queue, args.gold, args.out, args.take, args.order, args.seed)
    else:
        report(args.queue, args.gold)
    return 0


if __name__ == "__main__":
    sys.exit(main())
