"""Speed of `tage preannotate` on a big queue, in one process and under torchrun with several.

    .venv/bin/python benchmarks/bench_preannotate.py --model MODEL --queue QUEUE --work DIR \\
        [--limit 20000] [--processes 1 2] [--threads 2] [--batch-size 64]

QUEUE is an unannotated corpus, e.g. the ALFRED queue: ``tage import alfred
../shared/corpora/alfred/annotations.jsonl -o /tmp/alfred-queue`` (159,948 todo instructions). ``--limit N``
measures on its first N instructions (in manifest order), copied once to ``DIR/queue-N``: on a shared 2-core
machine the whole queue takes about half an hour a run. MODEL is a model folder (``scripts/demo.sh DIR`` trains
one in a few minutes: DIR/model/best); the speed depends on the architecture and on how long the decoders
run, not much on how good the model is.

Each run is the real command, in a fresh process (``python -m tage_data.cli preannotate``, or ``torchrun
--standalone --nproc_per_node=P -m tage_data.cli preannotate``), writing ``DIR/out-P``. The threads are split
between the processes (``--threads`` in all: 2 on a 2-core machine gives 2 threads to one process, 1 each to
two). Printed: the parsing rate (instructions suggested ÷ wall time of the parsing, all processes in
parallel, as ``--report`` gives it) and the end-to-end rate (÷ the command's whole wall time: start-up, model
loading, reading the queue and the one write included), with the machine's load average before each run.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from itertools import islice
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def prefix(queue: Path, limit: int | None, work: Path) -> Path:
    """The queue itself, or a copy of its first ``limit`` instructions (made once)."""
    if not limit:
        return queue
    from tage_data.corpus import load_manifest_or_none, write_corpus
    from tage_data.corpus import iter_records

    out = work / f"queue-{limit}"
    if (out / "manifest.json").exists():
        return out
    manifest = load_manifest_or_none(queue)
    files = []

    def instructions():
        for rec in islice(iter_records(queue), limit):
            files.append(rec.file.name)
            yield rec.instruction

    split_of = {f.path: f.split for f in manifest.files} if manifest else {}
    write_corpus(out, instructions(), name=f"{manifest.name if manifest else queue.stem}-first-{limit}",
                 file_of=lambda i, ins: (files[i], split_of.get(files[i], ins.split)))
    return out


def run(queue: Path, model: Path, work: Path, processes: int, threads: int, batch_size: int) -> dict:
    out, report = work / f"out-{processes}", work / f"report-{processes}.json"
    shutil.rmtree(out, ignore_errors=True)
    per_process = max(1, threads // processes)
    env = {**os.environ, "OMP_NUM_THREADS": str(per_process), "HF_HUB_OFFLINE": "1"}
    args = ["preannotate", str(queue), "--model", str(model), "-o", str(out), "--no-progress",
            "--threads", str(per_process), "--batch-size", str(batch_size), "--report", str(report)]
    if processes == 1:
        cmd = [sys.executable, "-m", "tage_data.cli", *args]
    else:
        torchrun = shutil.which("torchrun", path=str(Path(sys.executable).parent)) or "torchrun"
        cmd = [torchrun, "--standalone", f"--nproc_per_node={processes}", "-m", "tage_data.cli", *args]
    load = os.getloadavg()[0]
    start = time.monotonic()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.monotonic() - start
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{res.stderr[-3000:]}")
    r = json.loads(report.read_text(encoding="utf-8"))
    r.update(wall_seconds=round(wall, 1), end_to_end_per_second=round(r["suggested"] / wall, 1),
             threads_per_process=per_process, load_average_before=round(load, 2))
    shutil.rmtree(out, ignore_errors=True)  # a big copy of the queue: keep only the figures
    return r


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--queue", type=Path, required=True)
    ap.add_argument("--work", type=Path, required=True, help="a scratch folder for the prefix and the outputs")
    ap.add_argument("--limit", type=int, default=None, help="only the first N instructions")
    ap.add_argument("--processes", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="threads of all processes together")
    ap.add_argument("--batch-size", type=int, default=64)
    args = ap.parse_args(argv)

    args.work.mkdir(parents=True, exist_ok=True)
    queue = prefix(args.queue, args.limit, args.work)
    print(f"queue {queue} ({'first ' + str(args.limit) if args.limit else 'whole'}), model {args.model}, "
          f"{os.cpu_count()} CPUs, {args.threads} threads in all, batch {args.batch_size}")
    results = []
    for p in args.processes:
        r = run(queue, args.model, args.work, p, args.threads, args.batch_size)
        results.append(r)
        print(f"{p} process{'es' if p > 1 else ''} x {r['threads_per_process']} thread(s): {r['suggested']} suggested, "
              f"parsing {r['seconds']:.1f} s = {r['instructions_per_second']:.1f}/s; whole command {r['wall_seconds']:.1f} s "
              f"= {r['end_to_end_per_second']:.1f}/s (load average before: {r['load_average_before']})", flush=True)
    (args.work / "results.json").write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
