"""Inference speed of a trained model, and of its encoder alone in the same run: ms per instruction at batch 1,
instructions/s batched, and the two ratios of issue 16.

    .venv/bin/python benchmarks/bench_inference.py --model MODEL [--repeat 3] [--n 200] [--threads 2 1] [--parts]

MODEL is a model folder `tage train` wrote (its ``best/`` sub-folder): ``OUT/tage-seed13/best`` after
``benchmarks/bench_model_train.py --out OUT`` (the default, ``runs/bench-train/tage-seed13/best`` in the
checkout, is where that script writes without ``--out``), or ``DIR/model/best`` after ``scripts/demo.sh DIR``
(a short run on the bundled corpus: good enough for timing, not for scores). The times depend on the trained
decoders, not only on the architecture: decoding stops when the model predicts the end of the tasks, so an
untrained model (which rarely does) would be timed on longer decodes than a real one.

Texts: the release's test split from ../shared (skips cleanly when absent). Threads: 2 and 1 (torch
intra-op threads; the machine may be shared, so both are reported). Precision of the encoder: float32, and
bfloat16 where the CPU has it natively (`tage predict`'s default there).

The whole parse covers tokenisation, the encoder, both decoders and building the Instruction objects. The
encoder alone is the same model's encoder on the same texts in the same precision and batches: tokenisation
and the forward pass to its last hidden states. The two are timed alternately, instruction by instruction, so
a busy neighbour slows both alike. Printed ratios: whole parse ÷ encoder alone (mean latency at batch 1, issue
16's target ≤ 1.3; the ratio of the medians beside it is less swayed by a busy neighbour) and whole-parse
rate ÷ encoder-alone rate (batched; target ≥ 0.8). Every figure line ends with the CPU's flags (AMX,
AVX-512, AVX512_BF16 from /proc/cpuinfo), as absolute times differ about 4x between CPUs. ``--repeat`` runs
the whole set again, so the spread between repetitions shows how noisy the machine was.

``--parts`` also prints where a parse's time goes, in ms per instruction at batch 1 and batched: tokenising and
collating, the encoder, each decoder's once-per-decoding part of the BiLSTM's input gates ("prepare"), its
attention, LSTM cell and span detector (its BiLSTM apart) and the rest of its steps, the grounding tags,
building the Instruction objects, and how many decoder steps an instruction takes. Timers around those calls
(:class:`PartTimer`), in a separate pass after the ratios.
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
DEFAULT_MODEL = ROOT / "runs" / "bench-train" / "tage-seed13" / "best"  # bench_model_train.py's default --out


def cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU features that decide the encoder's speed and precision, e.g. "AMX yes, AVX-512 yes, AVX512_BF16 no"."""
    try:
        text = cpuinfo.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return "CPU flags unknown (no /proc/cpuinfo)"
    flags = set(next((line.split(":", 1)[1].split() for line in text.splitlines() if line.startswith("flags")), []))
    have = {"AMX": {"amx_tile", "amx_bf16"} <= flags, "AVX-512": "avx512f" in flags,
            "AVX512_BF16": "avx512_bf16" in flags}
    return ", ".join(f"{name} {'yes' if ok else 'no'}" for name, ok in have.items())


def cpu_name(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    try:
        for line in cpuinfo.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def encoder_alone(parser, texts: list[str]) -> None:
    """What the parser's encoder does for ``texts`` as one batch, and nothing more: tokenise, forward."""
    import torch

    bert = parser.model.encoder.bert
    enc = parser.tokenizer([t.split() for t in texts], is_split_into_words=True, truncation=True,
                           max_length=parser.cfg.encoder.max_subwords, padding=True, return_tensors="pt")
    with torch.inference_mode():
        bert(input_ids=enc["input_ids"], attention_mask=enc["attention_mask"]).last_hidden_state


class PartTimer:
    """Wall time summed over the calls of named parts of a :class:`~tage_model.predict.Parser`'s parse.

    Wraps module ``forward`` methods and functions while active (``with PartTimer(parser) as parts:``) and puts
    them back after; nested parts are timed inside their parent, so :meth:`table` reports what is left of a
    parent once its timed children are taken out ("rest")."""

    # (name, parent, owner path, attribute): owner "model" is parser.model, "predict" / "model_module" modules.
    PARTS = (
        ("tokenise + collate", "parse", "predict", "collate"),
        ("encoder", "model.parse", "model", "encode"),
        ("task decoder", "model.parse", "model", "decode_tasks"),
        ("task: prepare", "task decoder", "model.task_spans", "prepare"),
        ("task: attention", "task decoder", "model.task_attention", "forward"),
        ("task: LSTM cell", "task decoder", "model.task_cell", "forward"),
        ("task: span detector", "task decoder", "model.task_spans", "forward"),
        ("task: BiLSTM", "task: span detector", "model.task_spans.lstm", "forward"),
        ("argument decoder", "model.parse", "model", "decode_arguments"),
        ("argument: prepare", "argument decoder", "model.arg_spans", "prepare"),
        ("argument: attention", "argument decoder", "model.arg_attention", "forward"),
        ("argument: LSTM cell", "argument decoder", "model.arg_cell", "forward"),
        ("argument: span detector", "argument decoder", "model.arg_spans", "forward"),
        ("argument: BiLSTM", "argument: span detector", "model.arg_spans.lstm", "forward"),
        ("grounding tags", "model.parse", "model_module", "bio_tags"),
        ("model.parse", "parse", "model", "parse"),
        ("build Instructions", "parse", "predict", "to_instruction"),
    )

    def __init__(self, parser):
        import tage_model.model as model_module
        import tage_model.predict as predict

        self.roots = {"model": parser.model, "predict": predict, "model_module": model_module}
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._saved: list[tuple[object, str, object, bool]] = []

    def _owner(self, path: str):
        root, *rest = path.split(".")
        obj = self.roots[root]
        for name in rest:
            obj = getattr(obj, name, None)
        return obj

    def __enter__(self) -> "PartTimer":
        for name, _, path, attr in self.PARTS:
            owner = self._owner(path)
            if owner is None or not hasattr(owner, attr):
                continue  # e.g. the shared span detector's prepare-time BiLSTM, or a baseline model
            original, own = getattr(owner, attr), attr in vars(owner)
            self._saved.append((owner, attr, vars(owner).get(attr), own))
            setattr(owner, attr, self._timed(name, original))
        return self

    def __exit__(self, *exc) -> None:
        for owner, attr, before, own in reversed(self._saved):
            if own:
                setattr(owner, attr, before)
            else:
                delattr(owner, attr)  # the instance attribute hid the class's method
        self._saved.clear()

    def _timed(self, name, fn):
        def timed_call(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0
                self.calls[name] = self.calls.get(name, 0) + 1
        return timed_call

    def table(self, whole_seconds: float, n: int) -> list[tuple[str, float, float]]:
        """(part, ms per instruction, calls per instruction) in the order of PARTS, each parent followed by its
        children and its "rest"; the first row is the whole parse."""
        children: dict[str, list[str]] = {}
        for name, parent, _, _ in self.PARTS:
            if name in self.seconds:
                children.setdefault(parent, []).append(name)
        rows = [("whole parse", whole_seconds * 1000 / n, 1.0)]

        def walk(parent: str, depth: int, total: float) -> None:
            kids = children.get(parent, [])
            for kid in kids:
                rows.append(("  " * depth + kid, self.seconds[kid] * 1000 / n, self.calls[kid] / n))
                walk(kid, depth + 1, self.seconds[kid])
            if kids:
                rest = total - sum(self.seconds[k] for k in kids)
                rows.append(("  " * depth + "rest", rest * 1000 / n, float("nan")))

        walk("parse", 1, whole_seconds)
        return rows


def print_parts(parser, texts: list[str], n: int, batch: int, label: str, flags: str) -> None:
    """Where the time of a batch-1 and of a batched parse goes (:class:`PartTimer`)."""
    for mode, run, count in (("batch 1", lambda: [parser.parse(t) for t in texts[:n]], min(n, len(texts))),
                             (f"batch {batch}", lambda: parser.parse_many(texts, None, batch), len(texts))):
        with PartTimer(parser) as parts:
            whole = timed(run)
        print(f"{label} {mode}, where the time goes (ms per instruction; calls per instruction) [{flags}]")
        for name, ms, calls in parts.table(whole, count):
            print(f"    {name:<32} {ms:7.2f}" + ("" if calls != calls else f"   {calls:5.2f}"))


def timed(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, default=DEFAULT_MODEL,
                    help="a trained model folder (default: the first run of bench_model_train.py without --out)")
    ap.add_argument("--n", type=int, default=200, help="instructions timed at batch 1")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--threads", type=int, nargs="+", default=[2, 1])
    ap.add_argument("--precision", nargs="+", default=None, help="default: float32, and bfloat16 where native")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--parts", action="store_true", help="also print where a parse's time goes, part by part")
    args = ap.parse_args()

    release = SHARED / "corpora" / "tage-release" / "data" / "test.csv"
    if not release.exists():
        print(f"skipped: {release} is not there")
        return
    if not (args.model / "model.safetensors").exists():
        print(f"skipped: no trained model at {args.model} (pass --model: the best/ folder of a `tage train` run, "
              "e.g. of benchmarks/bench_model_train.py or scripts/demo.sh)")
        return
    import torch

    from tage_data.codecs.release_csv import read_release_csv
    from tage_model.predict import Parser, native_bfloat16

    texts = [r.input for r in read_release_csv(release)]
    by_length = sorted(texts, key=lambda t: len(t.split()))  # the batches parse_many makes
    precisions = args.precision or ["float32"] + (["bfloat16"] if native_bfloat16() else [])
    parsers = {p: Parser.from_pretrained(args.model, precision=p) for p in precisions}
    first = parsers[precisions[0]]
    flags = cpu_flags()
    print(f"machine: {platform.platform()}; {cpu_name()}; {flags}")
    print(f"model {args.model} ({first.cfg.model.kind}, encoder {first.cfg.encoder.name})")
    print(f"{len(texts)} test instructions, mean {statistics.mean(len(t.split()) for t in texts):.1f} tokens; "
          f"batch 1 on the first {min(args.n, len(texts))}")
    for rep in range(args.repeat):
        for threads in args.threads:
            torch.set_num_threads(threads)
            for precision, parser in parsers.items():
                for t in texts[:20]:  # warm-up
                    parser.parse(t)
                    encoder_alone(parser, [t])
                parse_ms, encoder_ms = [], []
                for i, t in enumerate(texts[: args.n]):
                    # Alternate which goes first, so neither always finds the caches warmed by the other.
                    runs = [(parse_ms, parser.parse, t), (encoder_ms, encoder_alone, parser, [t])]
                    for times, fn, *fn_args in (runs if i % 2 == 0 else runs[::-1]):
                        times.append(timed(fn, *fn_args) * 1000)
                parse_rate = len(texts) / timed(parser.parse_many, texts, None, args.batch)
                encoder_rate = len(texts) / sum(timed(encoder_alone, parser, by_length[k: k + args.batch])
                                                for k in range(0, len(by_length), args.batch))
                parse_ms.sort()
                p_mean, p_median = statistics.mean(parse_ms), statistics.median(parse_ms)
                p90 = parse_ms[int(len(parse_ms) * 0.9)]
                e_mean, e_median = statistics.mean(encoder_ms), statistics.median(encoder_ms)
                label = f"threads={threads} encoder {precision:<8}"
                print(f"{label} batch 1: whole parse mean {p_mean:.1f} ms (median {p_median:.1f}, p90 {p90:.1f}); "
                      f"encoder alone mean {e_mean:.1f} ms (median {e_median:.1f}); whole parse / encoder alone "
                      f"{p_mean / e_mean:.2f}x (medians: {p_median / e_median:.2f}x) [{flags}]", flush=True)
                print(f"{label} batch {args.batch}: whole parse {parse_rate:.0f} instructions/s; encoder alone "
                      f"{encoder_rate:.0f}/s; whole-parse rate / encoder-alone rate {parse_rate / encoder_rate:.2f} "
                      f"[{flags}]", flush=True)
                if args.parts:
                    print_parts(parser, texts, args.n, args.batch, label, flags)


if __name__ == "__main__":
    main()
