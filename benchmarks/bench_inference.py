"""Inference speed of a trained model: ms per instruction at batch 1, instructions/s batched.

    PYTHONPATH=$PWD /work/venv/bin/python benchmarks/bench_inference.py --model /tmp/tage-bench-train/tage-seed13/best

Texts: the release's test split from ../shared (skips cleanly when absent). Threads: 2 and 1 (torch
intra-op threads; the machine may be shared, so both are reported). Precision of the encoder: float32, and
bfloat16 where the CPU has it natively (`tage predict`'s default there). The time covers tokenisation,
the encoder, both decoders and building the Instruction objects. ``--repeat`` runs the whole set again, so
the spread between repetitions shows how noisy the machine was.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT / ".." / "shared"
sys.path.insert(0, str(ROOT))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", type=Path, default=Path("/tmp/tage-bench-train/tage-seed13/best"),
                    help="a trained model folder (default: the first run of bench_model_train.py)")
    ap.add_argument("--n", type=int, default=200, help="instructions timed at batch 1")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--threads", type=int, nargs="+", default=[2, 1])
    ap.add_argument("--precision", nargs="+", default=None, help="default: float32, and bfloat16 where native")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()

    release = SHARED / "corpora" / "tage-release" / "data" / "test.csv"
    if not release.exists():
        print(f"skipped: {release} is not there")
        return
    if not (args.model / "model.safetensors").exists():
        print(f"skipped: no trained model at {args.model} (run benchmarks/bench_model_train.py, or pass --model)")
        return
    import torch

    from tage_data.codecs.release_csv import read_release_csv
    from tage_model.predict import Parser, native_bfloat16

    texts = [r.input for r in read_release_csv(release)]
    precisions = args.precision or ["float32"] + (["bfloat16"] if native_bfloat16() else [])
    parsers = {p: Parser.from_pretrained(args.model, precision=p) for p in precisions}
    first = parsers[precisions[0]]
    print(f"machine: {platform.platform()}; model {args.model} ({first.cfg.model.kind}, encoder {first.cfg.encoder.name})")
    print(f"{len(texts)} test instructions, mean {statistics.mean(len(t.split()) for t in texts):.1f} tokens")
    for rep in range(args.repeat):
        for threads in args.threads:
            torch.set_num_threads(threads)
            for precision, parser in parsers.items():
                for t in texts[:20]:
                    parser.parse(t)  # warm-up
                times = []
                for t in texts[: args.n]:
                    t0 = time.perf_counter()
                    parser.parse(t)
                    times.append((time.perf_counter() - t0) * 1000)
                t0 = time.perf_counter()
                parser.parse_many(texts, batch_size=args.batch)
                batched = len(texts) / (time.perf_counter() - t0)
                times.sort()
                print(f"threads={threads} encoder {precision:<8}: batch 1: mean {statistics.mean(times):.1f} ms, "
                      f"median {times[len(times) // 2]:.1f} ms, p90 {times[int(len(times) * 0.9)]:.1f} ms per "
                      f"instruction; batch {args.batch}: {batched:.0f} instructions/s", flush=True)


if __name__ == "__main__":
    main()
