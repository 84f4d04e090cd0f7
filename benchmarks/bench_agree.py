"""Wall and CPU time of `tage agree` on two copies of a corpus, with the CPU's vector flags.

    python benchmarks/bench_agree.py CORPUS --workdir DIR [--mode copy|synthesise|perturb] [--rate 0.1]

* ``copy``: CORPUS against a byte copy of it (an unannotated queue is compared with --all-statuses; the figures
  are then all undefined, the timing is the point: reading, matching by id, the per-token arrays);
* ``synthesise``: CORPUS's instructions given made-up annotations (a task on the first word and after each
  "and", arguments on the word after "the"/"a", a grounding chunk on each), against a perturbed copy;
* ``perturb``: CORPUS (annotated, e.g. the tagE release) against a perturbed copy.

The perturbation touches a seeded ``--rate`` of the instructions, one change each, in turn: a task retyped, an
argument dropped, an argument span widened by one token (relaxed F1 still matches it) and a grounding chunk given
another class. Each timed run is a fresh `python -m tage_data agree A B --json` process (interpreter start
included, as a user sees it); the copies are prepared beforehand and not timed. Nothing is hard-coded: for the
ALFRED queue, first `tage import alfred .../annotations.jsonl -o /tmp/alfred-queue`.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

from tage_data.corpus import iter_instructions, write_corpus
from tage_data.grounding import chunks
from tage_data.inventory import DEFAULT_VOCABULARY, load_inventory, load_vocabulary
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Status, Task


def cpu_flags() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return "unknown"
    flags = next((line.split(":", 1)[1].split() for line in text.splitlines() if line.startswith("flags")), [])
    model = next((line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith("model name")), "")
    wanted = sorted(f for f in flags if f.startswith(("amx", "avx512")))
    return f"{model or platform.processor()}; {os.cpu_count()} CPUs; " + (" ".join(wanted) or "no amx/avx512")


def _pick(word: str, choices: list[str], salt: str) -> str:
    return choices[int.from_bytes(hashlib.blake2b(f"{salt}:{word}".encode(), digest_size=4).digest(), "big") % len(choices)]


def synthesise(ins: Instruction, task_types: list[str], arg_types: list[str], classes: list[str]) -> Instruction:
    words = [w.lower() for w in ins.tokens]
    n = len(words)
    heads = [0] + [i + 1 for i, w in enumerate(words[:-1]) if w == "and"]
    tags = ["O"] * n
    tasks = []
    for k, h in enumerate(heads):
        end = heads[k + 1] - 1 if k + 1 < len(heads) else n - 1
        args = []
        for i in range(h + 1, end):
            if words[i] in ("the", "a") and i + 1 <= end:
                args.append(Argument(span=Span(start=i + 1, end=i + 1), type=_pick(words[i + 1], arg_types, "arg")))
                tags[i + 1] = "B-" + _pick(words[i + 1], classes, "class")
        tasks.append(Task(span=Span(start=h, end=h), type=_pick(words[h], task_types, "task"), arguments=tuple(args)))
    return ins.model_copy(update={"tasks": tuple(tasks), "status": Status.done,
                                  "grounding": (GroundingLayer(vocabulary=DEFAULT_VOCABULARY, tags=tuple(tags)),)})


def perturb(ins: Instruction, k: int, task_types: list[str], classes: list[str]) -> Instruction:
    """One change of kind ``k % 4`` where the instruction has room for it (else unchanged)."""
    kind = k % 4
    tasks = list(ins.tasks)
    if kind == 0 and tasks:
        t = tasks[0]
        tasks[0] = dataclasses.replace(t, type=next(x for x in task_types if x != t.type))
    elif kind == 1 and tasks and tasks[-1].arguments:
        tasks[-1] = dataclasses.replace(tasks[-1], arguments=tasks[-1].arguments[:-1])
    elif kind == 2 and tasks and tasks[0].arguments and tasks[0].arguments[0].span.start > 0:
        a = tasks[0].arguments[0]
        wider = dataclasses.replace(a, span=Span(start=a.span.start - 1, end=a.span.end))
        tasks[0] = dataclasses.replace(tasks[0], arguments=(wider, *tasks[0].arguments[1:]))
    elif kind == 3 and ins.grounding and (found := chunks(ins.grounding[0].tags)):
        g, c = ins.grounding[0], found[0]
        other = next(x for x in classes if x != c.label)
        tags = list(g.tags)
        for j in range(c.start, c.end + 1):
            tags[j] = ("B-" if j == c.start else "I-") + other
        return ins.model_copy(update={"grounding": (GroundingLayer(vocabulary=g.vocabulary, tags=tuple(tags)),
                                                    *ins.grounding[1:])})
    return ins.model_copy(update={"tasks": tuple(tasks)})


def chosen(ident: str, seed: int, rate: float) -> bool:
    h = int.from_bytes(hashlib.blake2b(f"{seed}:{ident}".encode(), digest_size=8).digest(), "big")
    return h / 2 ** 64 < rate


def prepare(corpus: Path, workdir: Path, mode: str, rate: float, seed: int) -> tuple[Path, Path, int]:
    inv = load_inventory()
    classes = sorted(load_vocabulary(DEFAULT_VOCABULARY).class_names)
    task_types, arg_types = list(inv.task_types), list(inv.argument_types)
    if mode == "copy":
        b = workdir / "b"
        if b.exists():
            shutil.rmtree(b)
        (shutil.copytree if corpus.is_dir() else shutil.copy2)(corpus, b)
        return corpus, b, 0
    a = corpus
    if mode == "synthesise":
        a = workdir / "a"
        write_corpus(a, (synthesise(i, task_types, arg_types, classes) for i in iter_instructions(corpus)), name="a")
    changed = 0

    def perturbed():
        nonlocal changed
        for i in iter_instructions(a):
            if chosen(i.id, seed, rate):
                j = perturb(i, changed, task_types, classes)
                changed += j != i
                yield j
            else:
                yield i

    write_corpus(workdir / "b", perturbed(), name="b")
    return a, workdir / "b", changed


def time_agree(a: Path, b: Path, all_statuses: bool) -> tuple[float, float, dict]:
    cmd = [sys.executable, "-m", "tage_data", "agree", str(a), str(b), "--json", "--top", "5"]
    cmd += ["--all-statuses"] if all_statuses else []
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"tage agree failed ({proc.returncode}): {proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, json.loads(proc.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("corpus", type=Path)
    ap.add_argument("--workdir", type=Path, required=True, help="where the copies are written (outside the repo)")
    ap.add_argument("--mode", choices=("copy", "synthesise", "perturb"), default="copy")
    ap.add_argument("--rate", type=float, default=0.1, help="share of instructions perturbed")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    args.workdir.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    a, b, changed = prepare(args.corpus, args.workdir, args.mode, args.rate, args.seed)
    print(f"prepared {args.mode} copies in {time.perf_counter() - t:.1f} s ({changed} instructions perturbed)")
    unannotated = not any(i.status is not Status.todo for i in iter_instructions(a))
    runs = [time_agree(a, b, unannotated) for _ in range(args.repeat)]
    wall, cpu, report = min(runs, key=lambda r: r[0])
    p = report["pairs"][0]
    print(f"tage agree {a} {b}{' --all-statuses' if unannotated else ''}: {wall:.2f} s wall, {cpu:.2f} s CPU "
          f"(best of {len(runs)}: {', '.join(f'{r[0]:.2f}' for r in runs)}); {p['compared']} instructions, "
          f"{p['tokens']} tokens compared")
    for tier, c in p["tiers"].items():
        print(f"  {tier:9s} F1 exact {c['f1_exact']}, relaxed {c['f1_relaxed']} ({c['exact']}/{c['relaxed']} of {c['a']}+{c['b']})")
    print("  alpha " + ", ".join(f"{k} {v}" for k, v in p["alpha"].items()))
    print("  kappa " + ", ".join(f"{k} {v}" for k, v in p["kappa"].items()))
    print(f"  {report['disagreements']['instructions']} instructions with a disagreement")
    print(f"cpu: {cpu_flags()}; python {platform.python_version()}")


if __name__ == "__main__":
    main()
