"""A simulated active-learning run on the tagE release (issue 14): random order against lowest confidence.

    PYTHONPATH=. .venv/bin/python benchmarks/active_learning.py --corpus CORPUS --out OUT \\
        [--seeds 13 14 15] [--start 100] [--step 100] [--rounds 4] [--epochs 6] [--min-steps 150] \\
        [--workers 2] [--second-worker-at 17:40] [--set train.lr=2e-4 ...]
    PYTHONPATH=. .venv/bin/python benchmarks/active_learning.py --out OUT --report   # the table only

CORPUS is the imported release (``tage import tage-release``: train, dev and test splits). For each seed, a
seeded shuffle of the train split gives the start set (its first ``--start`` instructions, round 0, shared by
both strategies) and the *random* order of the rest. Each later round adds ``--step`` instructions of the pool
(the train instructions not yet chosen):

* **random**: the next ones of that shuffle (so the random sets are nested and known in advance);
* **uncertainty**: the ones the previous round's model is least sure of: the lowest calibrated instruction
  score (``SuggestionLayer.score``, tage_data/suggestions.py ``layer_score``: the lowest score of the
  instruction's suggested tasks, arguments and chunks, 0 when the model finds nothing), ties in the order
  of the seed's shuffle.

Every round trains from scratch with the recipe (tage_model/configs/tage.toml) on the chosen instructions,
selects on the whole dev split as the recipe does, is calibrated on it (train.calibrate), and is scored on the
test split (strict F1 of the paper, without and with grounding, tage_data/scoring.py). The short schedule is
``--epochs`` epochs, or more where that is under ``--min-steps`` optimiser steps, with the recipe's linear
decay, warmed up over ``--warmup-share`` of the steps (the recipe's 100 warm-up steps would be longer than a
whole short run on 100 instructions).

Rounds run as separate processes (``--workers`` at most at once, one torch thread each unless ``--set
train.threads=N``); an uncertainty round waits for the previous one, the random rounds do not wait for
anything. ``--second-worker-at HH:MM`` (UTC) starts the second worker only from then on. Each round's folder
``OUT/seed<S>/<strategy>-<size>`` holds its chosen ids, training corpus, log, model (``train/best``) and
``result.json``; a round with a ``result.json`` is reused when the script is run again, and a round stopped
during training resumes from its ``train/last``. The table (one row per train size: mean ± sd over seeds of
each strategy's test F1, and of the paired difference uncertainty − random) is printed and written, with every
round's figures, to ``OUT/results.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from multiprocessing import get_context
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

START, RANDOM, UNCERTAINTY = "start", "random", "uncertainty"
STRATEGIES = (RANDOM, UNCERTAINTY)
RESULT = "result.json"


# -- what each round trains on -------------------------------------------------------------------------------
def seeded_order(pool: Sequence[str], seed: int) -> list[str]:
    """The seed's shuffle of the pool: its first instructions are the start set, the rest the random order."""
    order = list(pool)
    random.Random(seed).shuffle(order)
    return order


def lowest_confidence(scores: dict[str, float], k: int, tiebreak: Sequence[str]) -> list[str]:
    """The ``k`` ids of lowest score, equal scores in the order of ``tiebreak`` (the seed's shuffle: a model
    that finds nothing scores 0 for many instructions, and file order would not be a neutral choice)."""
    rank = {ident: i for i, ident in enumerate(tiebreak)}
    return sorted(scores, key=lambda ident: (scores[ident], rank[ident]))[:k]


@dataclass(frozen=True, order=True)
class Round:
    """One training run of the simulation: ``size`` train instructions chosen by ``strategy`` for ``seed``."""

    seed: int
    strategy: str  # START (round 0), RANDOM or UNCERTAINTY
    size: int

    @property
    def name(self) -> str:
        return f"seed{self.seed}/{self.strategy}-{self.size}"


@dataclass
class Settings:
    corpus: str
    out: str
    seeds: list[int] = field(default_factory=lambda: [13, 14, 15])
    start: int = 100
    step: int = 100
    rounds: int = 4  # rounds after round 0
    epochs: int = 6
    min_steps: int = 150  # and at least this many optimiser steps
    warmup_share: float = 0.06  # the recipe's 100 of its 24 x 74 steps
    threads: int = 1
    overrides: list[str] = field(default_factory=list)
    recipe: str = str(ROOT / "tage_model" / "configs" / "tage.toml")

    def folder(self, r: Round) -> Path:
        return Path(self.out) / r.name


def plan(s: Settings) -> list[Round]:
    rounds = []
    for seed in s.seeds:
        rounds.append(Round(seed, START, s.start))
        rounds += [Round(seed, st, s.start + k * s.step) for st in STRATEGIES for k in range(1, s.rounds + 1)]
    return rounds


def previous(r: Round, s: Settings) -> Round | None:
    """The round an uncertainty round selects with (its model and its instructions); None for the others."""
    if r.strategy != UNCERTAINTY:
        return None
    size = r.size - s.step
    return Round(r.seed, START if size == s.start else UNCERTAINTY, size)


def finished(r: Round, s: Settings) -> bool:
    return (s.folder(r) / RESULT).exists()


def next_rounds(pending: Iterable[Round], running: set[Round], s: Settings) -> list[Round]:
    """The pending rounds that can start now, the most urgent first: start and uncertainty rounds (each waits
    for the one before it, so they make the simulation's longest chain), lowest round first; then the random
    rounds, largest first, so that the small ones fill the end."""
    ready = [r for r in pending if r not in running and not finished(r, s)
             and ((p := previous(r, s)) is None or finished(p, s))]
    return sorted(ready, key=lambda r: (r.strategy == RANDOM, -r.size if r.strategy == RANDOM else r.size, r.seed))


# -- one round -----------------------------------------------------------------------------------------------
def write_json(path: Path, data) -> None:
    from tage_data.atomic import atomic_write

    with atomic_write(path) as f:
        f.write(json.dumps(data, indent=2) + "\n")


def pool_ids(corpus: str) -> list[str]:
    from tage_data.corpus import iter_instructions

    return [i.id for i in iter_instructions(corpus) if i.split == "train"]


def choose(r: Round, s: Settings, log: Callable[[str], None]) -> dict:
    """The round's train ids (``ids``) and, for an uncertainty round, how the added ones were scored."""
    chosen = s.folder(r) / "chosen.json"
    if chosen.exists():
        return json.loads(chosen.read_text(encoding="utf-8"))
    order = seeded_order(pool_ids(s.corpus), r.seed)
    if r.strategy != UNCERTAINTY:
        data = {"ids": order[: r.size]}
    else:
        from tage_data.corpus import iter_instructions
        from tage_model.predict import Parser

        before = previous(r, s)
        taken = set(json.loads((s.folder(before) / "chosen.json").read_text(encoding="utf-8"))["ids"])
        rest = [i for i in iter_instructions(s.corpus) if i.split == "train" and i.id not in taken]
        t0 = time.monotonic()
        parser = Parser.from_pretrained(s.folder(before) / "train" / "best", threads=s.threads, precision="float32")
        scored = parser.parse_scored([" ".join(i.tokens) for i in rest], [i.id for i in rest])
        scores = {i.id: layer.score for i, (_, layer) in zip(rest, scored)}
        added = lowest_confidence(scores, s.step, order)
        ids = [i for i in order if i in taken] + added
        data = {"ids": ids, "added": added, "calibrated": parser.calibration is not None,
                "scoring_seconds": round(time.monotonic() - t0, 1),
                "added_scores": [scores[i] for i in added],
                "pool_score_mean": round(statistics.mean(scores.values()), 4),
                "added_score_mean": round(statistics.mean(scores[i] for i in added), 4),
                "pool_zero_scores": sum(1 for v in scores.values() if v == 0.0)}
        log(f"scored {len(rest)} pool instructions in {data['scoring_seconds']} s; the {len(added)} lowest "
            f"(mean score {data['added_score_mean']}, pool mean {data['pool_score_mean']}) added")
    write_json(chosen, data)
    return data


def short_schedule(size: int, batch_size: int, epochs: int, min_steps: int, warmup_share: float) -> tuple[int, int]:
    """(epochs, warm-up steps) of a round on ``size`` instructions: ``epochs`` epochs, more where that would be
    under ``min_steps`` optimiser steps (a fixed number of epochs of a small set is too few updates for a
    model whose scores mean anything), warmed up over ``warmup_share`` of the steps."""
    batches = math.ceil(size / batch_size)
    epochs = max(epochs, math.ceil(min_steps / batches))
    return epochs, max(1, round(warmup_share * epochs * batches))


def schedule_overrides(size: int, s: Settings) -> list[str]:
    from tage_model.config import load_config

    batch = load_config(s.recipe, s.overrides).train.batch_size
    epochs, warmup = short_schedule(size, batch, s.epochs, s.min_steps, s.warmup_share)
    return [f"train.epochs={epochs}", f"train.warmup_steps={warmup}", f"train.threads={s.threads}",
            "train.progress=false"]


def run_round(r: Round, s: Settings) -> dict:
    """Choose, train, test one round (in its own process); the finished ``result.json`` is returned as it is."""
    folder = s.folder(r)
    if (folder / RESULT).exists():
        return json.loads((folder / RESULT).read_text(encoding="utf-8"))
    import shutil

    import torch

    from tage_data.corpus import read_instructions, write_jsonl
    from tage_data.scoring import score_instructions
    from tage_model.config import load_config
    from tage_model.predict import Parser
    from tage_model.train import train

    torch.set_num_threads(s.threads)
    folder.mkdir(parents=True, exist_ok=True)
    log_file = open(folder / "log.txt", "a", encoding="utf-8")

    def log(line: str) -> None:
        log_file.write(f"{datetime.now(timezone.utc):%H:%M:%S} {line}\n")
        log_file.flush()

    t0, load0 = time.monotonic(), os.getloadavg()[0]
    data = choose(r, s, log)
    chosen = set(data["ids"])
    everything = read_instructions(s.corpus)
    corpus = folder / "corpus.jsonl"  # the chosen train instructions and the whole dev split
    if not corpus.exists():
        write_jsonl(corpus, [i for i in everything if (i.split == "train" and i.id in chosen) or i.split == "dev"])
    # train.train_split=train: a round learns only the chosen instructions, and dev stays held out for best/ and
    # the calibration (the recipe itself also learns dev).
    overrides = [f"train.corpus={corpus}", f"train.out={folder / 'train'}", f"train.seed={r.seed}",
                 "train.train_split=train", *schedule_overrides(r.size, s), *s.overrides]
    cfg = load_config(s.recipe, overrides)
    t1 = time.monotonic()
    res = train(cfg, log=log)
    t2 = time.monotonic()
    test = [i for i in everything if i.split == "test"]
    parser = Parser.from_pretrained(folder / "train" / "best", threads=s.threads, precision="float32")
    scores = score_instructions(test, parser.parse_instructions(test)).as_dict()
    t3 = time.monotonic()
    cal = res.calibration
    result = {"seed": r.seed, "strategy": r.strategy, "size": r.size, "train_instructions": len(chosen),
              "test": {k: scores[k] for k in ("precision", "recall", "f1", "precision_grounded", "recall_grounded",
                                              "f1_grounded")},
              "dev": res.best_dev, "best_epoch": res.best_epoch, "steps": res.steps, "stopped_because": res.stopped_because,
              "temperatures": asdict(cal.temperatures) if cal else None,
              "selection": {k: v for k, v in data.items() if k not in ("ids", "added_scores")},
              "seconds": {"choose": round(t1 - t0, 1), "train": round(t2 - t1, 1), "test": round(t3 - t2, 1),
                          "total": round(t3 - t0, 1)},
              "load_average": [round(load0, 2), round(os.getloadavg()[0], 2)],
              "overrides": overrides, "finished": f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M:%S} UTC"}
    write_json(folder / RESULT, result)
    shutil.rmtree(folder / "train" / "last", ignore_errors=True)  # only a stopped run needs it (~300 MB)
    log(f"test F1 {result['test']['f1']:.4f}, grounded {result['test']['f1_grounded']:.4f}; {result['seconds']}")
    log_file.close()
    return result


# -- running them ----------------------------------------------------------------------------------------------
def workers_now(workers: int, second_at: datetime | None) -> int:
    """How many rounds may run at once now: one until ``second_at`` (UTC), ``workers`` from then on."""
    if second_at is not None and datetime.now(timezone.utc) < second_at:
        return 1
    return workers


def run_all(s: Settings, workers: int, second_at: datetime | None, echo=print) -> list[str]:
    """Every round of the plan, at most ``workers_now`` at once, each in a fresh process; the failures."""
    pending = [r for r in plan(s) if not finished(r, s)]
    failed: list[str] = []
    blocked: set[Round] = set()
    # One process per round (max_tasks_per_child=1): each starts with its own threads and frees its memory.
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), max_tasks_per_child=1) as pool:
        running: dict = {}
        while pending or running:
            for r in next_rounds([p for p in pending if p not in blocked], set(running.values()), s):
                if len(running) >= workers_now(workers, second_at):
                    break
                echo(f"{datetime.now(timezone.utc):%H:%M:%S} start {r.name} (load {os.getloadavg()[0]:.2f})")
                running[pool.submit(run_round, r, s)] = r
                pending.remove(r)
            if not running:
                if pending:  # what is left waits for a round that failed
                    failed += [f"{r.name}: not run, an earlier round failed" for r in pending]
                break
            done, _ = wait(running, timeout=30, return_when=FIRST_COMPLETED)  # wakes to start the second worker
            for fut in done:
                r = running.pop(fut)
                try:
                    res = fut.result()
                except Exception as e:  # one failed round stops its chain, not the others
                    failed.append(f"{r.name}: {type(e).__name__}: {e}")
                    blocked |= {p for p in pending if p.seed == r.seed and p.strategy != RANDOM}
                    echo(f"{datetime.now(timezone.utc):%H:%M:%S} FAILED {failed[-1]}")
                    continue
                echo(f"{datetime.now(timezone.utc):%H:%M:%S} done  {r.name}: test F1 {res['test']['f1']:.3f}, "
                     f"grounded {res['test']['f1_grounded']:.3f} ({res['seconds']['total'] / 60:.1f} min)")
    return failed


# -- the table -------------------------------------------------------------------------------------------------
def mean_sd(values: Sequence[float]) -> str:
    if not values:
        return "-"
    if len(values) == 1:
        return f"{values[0]:.3f} (n=1)"  # no spread to give
    return f"{statistics.mean(values):.3f} ± {statistics.stdev(values):.3f}"


def table(results: list[dict]) -> list[dict]:
    """One row per train size: each strategy's test F1 per seed (round 0 counts for both) and the paired
    differences uncertainty − random, without and with grounding."""
    by = {(r["seed"], r["strategy"], r["size"]): r for r in results}
    seeds = sorted({r["seed"] for r in results})
    rows = []
    for size in sorted({r["size"] for r in results}):
        row: dict = {"size": size}
        for metric in ("f1", "f1_grounded"):
            per: dict[str, dict[int, float]] = {st: {} for st in STRATEGIES}
            for st in STRATEGIES:
                for seed in seeds:
                    r = by.get((seed, st, size)) or by.get((seed, START, size))
                    if r is not None:
                        per[st][seed] = r["test"][metric]
            paired = sorted(set(per[RANDOM]) & set(per[UNCERTAINTY]))
            row[metric] = {**{st: list(per[st].values()) for st in STRATEGIES},
                           "difference": [round(per[UNCERTAINTY][x] - per[RANDOM][x], 4) for x in paired],
                           "seeds": paired}
        rows.append(row)
    return rows


def print_table(rows: list[dict], echo=print) -> None:
    echo(f"{'train':>5}  {'random F1':<15} {'uncertainty F1':<15} {'diff (u - r)':<16} "
         f"{'random F1 gr.':<15} {'uncert. F1 gr.':<15} {'diff gr. (u - r)':<16} seeds")
    for row in rows:
        a, b = row["f1"], row["f1_grounded"]
        echo(f"{row['size']:>5}  {mean_sd(a[RANDOM]):<15} {mean_sd(a[UNCERTAINTY]):<15} {mean_sd(a['difference']):<16} "
             f"{mean_sd(b[RANDOM]):<15} {mean_sd(b[UNCERTAINTY]):<15} {mean_sd(b['difference']):<16} "
             f"{len(a['seeds'])}")


def collect(s: Settings) -> list[dict]:
    return [json.loads((s.folder(r) / RESULT).read_text(encoding="utf-8")) for r in plan(s) if finished(r, s)]


def utc_today_at(hhmm: str) -> datetime:
    h, m = (int(x) for x in hhmm.split(":"))
    return datetime.now(timezone.utc).replace(hour=h, minute=m, second=0, microsecond=0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--corpus", type=Path, help="the imported release (train, dev, test)")
    ap.add_argument("--out", type=Path, required=True, help="folder of the rounds and results.json")
    ap.add_argument("--seeds", type=int, nargs="+", default=[13, 14, 15])
    ap.add_argument("--start", type=int, default=100, help="train instructions of round 0")
    ap.add_argument("--step", type=int, default=100, help="instructions added per round")
    ap.add_argument("--rounds", type=int, default=4, help="rounds after round 0")
    ap.add_argument("--epochs", type=int, default=6, help="epochs of a round (the short schedule) ...")
    ap.add_argument("--min-steps", type=int, default=150, help="... or more, to make at least this many steps")
    ap.add_argument("--warmup-share", type=float, default=0.06, help="warm-up steps as a share of a run's steps")
    ap.add_argument("--workers", type=int, default=2, help="rounds running at once (one process each)")
    ap.add_argument("--second-worker-at", default=None, metavar="HH:MM", help="UTC time before which only one runs")
    ap.add_argument("--set", nargs="*", default=[], help="more config overrides, e.g. train.lr=2e-4")
    ap.add_argument("--report", action="store_true", help="print the table of the finished rounds, run nothing")
    args = ap.parse_args(argv)

    settings_file = args.out / "settings.json"
    if args.report:
        s = Settings(**json.loads(settings_file.read_text(encoding="utf-8")))
        failed: list[str] = []
    else:
        if args.corpus is None:
            ap.error("--corpus is needed to run the simulation")
        s = Settings(corpus=str(args.corpus), out=str(args.out), seeds=args.seeds, start=args.start, step=args.step,
                     rounds=args.rounds, epochs=args.epochs, min_steps=args.min_steps, warmup_share=args.warmup_share, overrides=args.set)
        if settings_file.exists():  # reused rounds must have been made the same way
            old = json.loads(settings_file.read_text(encoding="utf-8"))
            changed = [k for k in ("corpus", "start", "step", "epochs", "min_steps", "warmup_share", "threads", "overrides")
                       if old.get(k) != asdict(s)[k]]
            if changed:
                ap.error(f"{settings_file} was written with other {', '.join(changed)}; use another --out")
        args.out.mkdir(parents=True, exist_ok=True)
        write_json(settings_file, asdict(s))
        os.environ.setdefault("OMP_NUM_THREADS", str(s.threads))  # the spawned rounds inherit it
        os.environ.setdefault("MKL_NUM_THREADS", str(s.threads))
        t0 = time.monotonic()
        second_at = utc_today_at(args.second_worker_at) if args.second_worker_at else None
        failed = run_all(s, args.workers, second_at, echo=lambda line: print(line, flush=True))
        print(f"wall time {(time.monotonic() - t0) / 60:.1f} min")
    from benchmarks.bench_inference import cpu_flags, cpu_name

    results = collect(s)
    rows = table(results)
    print(f"\n{cpu_name()}; {cpu_flags()}; {os.cpu_count()} cores; load now {os.getloadavg()[0]:.2f}")
    print(f"schedule: {s.epochs} epochs per round, at least {s.min_steps} steps, warm-up {s.warmup_share:.0%} of the steps, "
          f"{s.threads} torch thread(s) per round; overrides {s.overrides or 'none'}")
    print_table(rows)
    write_json(args.out / "results.json", {"settings": asdict(s), "table": rows, "rounds": results,
                                           "cpu": f"{cpu_name()}; {cpu_flags()}", "failed": failed})
    print(f"\nresults: {args.out / 'results.json'}")
    for f in failed:
        print(f"failed: {f}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
