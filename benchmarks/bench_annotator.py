"""How fast `tage annotate` opens a big queue and answers a key.

    PYTHONPATH=. python benchmarks/bench_annotator.py [--n 200000] [--keys 40]

1. Writes a generated corpus of N invented instructions (a tenth annotated and done).
2. Times opening it in-process (index the lines, scan statuses, open the journal: what `tage annotate` does
   before the first screen).
3. Starts the real `python -m tage_data.cli annotate` in a pseudo-terminal and times process start to the
   first screen (Python and Textual start-up included).
4. Keypress-to-screen latency in that terminal: the time from writing a key to the last byte of the
   redrawn screen, for moving in the queue (j/k) and moving the token cursor (right/left) with an
   instruction open, and for an edit (``d``, which journals and fsyncs before it shows). Prints the median, 95th percentile and maximum.
5. The same latency for a minimal Textual app (one Static updated per key), measured the same way: the
   floor that Textual and this machine set, so the annotator's own share is the difference.
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tage_data.corpus import write_corpus  # noqa: E402
from tage_data.model import Argument, Instruction, Span, Status, Task, tokenize  # noqa: E402

OBJECTS = ["mug", "book", "plate", "towel", "lamp", "remote", "apple", "bottle", "pillow", "box"]
PLACES = ["table", "shelf", "counter", "sofa", "desk", "sink", "bed", "cabinet", "floor", "chair"]


def generate(n: int):
    for i in range(n):
        obj, place = OBJECTS[i % 10], PLACES[(i // 10) % 10]
        text = f"please put the {obj} number {i} on the {place} near the window"
        toks = tokenize(text)
        if i % 10 == 0:
            tasks = (Task(span=Span(start=1, end=1), type="Placing",
                          arguments=(Argument(span=Span(start=3, end=3), type="Theme"),
                                     Argument(span=Span(start=8, end=8), type="Goal"))),)
            yield Instruction(id=f"bench/{i:06d}", text=text, tokens=toks, tasks=tasks, split="train", status=Status.done)
        else:
            yield Instruction(id=f"bench/{i:06d}", text=text, tokens=toks, split="train")


def open_in_process(corpus: Path, repeats: int = 3) -> float:
    from annotator.state import AnnotatorState

    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        state = AnnotatorState.open(corpus, annotator="bench")
        best = min(best, time.perf_counter() - t)
        assert len(state.store) > 0
        state.close()
    return best


def drain(child, seconds: float = 0.25) -> None:
    """Read until the terminal has been quiet for ``seconds``."""
    import pexpect

    while True:
        try:
            child.read_nonblocking(65536, timeout=seconds)
        except pexpect.TIMEOUT:
            return


def key_latency(child, key: bytes) -> float:
    """Key written -> last byte of the redraw (output then stays quiet for 30 ms)."""
    import pexpect

    drain(child)
    t = time.perf_counter()
    child.send(key)
    child.read_nonblocking(65536, timeout=5)
    last = time.perf_counter()
    while True:
        try:
            child.read_nonblocking(65536, timeout=0.03)
            last = time.perf_counter()
        except pexpect.TIMEOUT:
            return last - t


def pty_session(corpus: Path, keys: int, edits: bool = True) -> tuple[float, dict[str, list[float]]]:
    import pexpect

    env = {**os.environ, "PYTHONPATH": str(ROOT), "TERM": "xterm-256color"}
    t0 = time.perf_counter()
    child = pexpect.spawn(sys.executable, ["-m", "tage_data.cli", "annotate", str(corpus), "--annotator", "bench"],
                          env=env, dimensions=(40, 120), timeout=60)
    child.delaybeforesend = None  # pexpect sleeps 50 ms before every send by default
    child.expect(rb"done [\d,]+/")
    first_screen = time.perf_counter() - t0

    quiet = functools.partial(drain, child)
    latency = functools.partial(key_latency, child)

    quiet(1.0)
    out: dict[str, list[float]] = {"queue j/k": [], "token cursor right/left": [],
                                   "d on a valid instruction (an edit: journal write + fsync first)": []}
    for i in range(keys):
        out["queue j/k"].append(latency(b"j" if i % 2 == 0 else b"k"))
    child.send(b"\r")
    quiet(1.0)
    for i in range(keys):
        out["token cursor right/left"].append(latency(b"\x1b[C" if i % 2 == 0 else b"\x1b[D"))
    for i in range(keys if edits else 0):  # 'd' on an unannotated instruction asks for confirmation instead
        out["d on a valid instruction (an edit: journal write + fsync first)"].append(latency(b"d"))
    child.send(b"\x1b")
    quiet(0.5)
    child.send(b"q")
    child.expect(pexpect.EOF, timeout=120)
    child.close()
    return first_screen, out


MINIMAL_APP = """
from textual.app import App
from textual.widgets import Static

class Minimal(App):
    BINDINGS = [("j", "step"), ("k", "step"), ("q", "quit")]
    n = 0

    def compose(self):
        yield Static("done 0/", id="s")

    def action_step(self):
        self.n += 1
        self.query_one("#s").update(f"done {self.n}/")

Minimal().run()
"""


def minimal_baseline(tmp: Path, keys: int) -> list[float]:
    import pexpect

    script = tmp / "minimal_app.py"
    script.write_text(MINIMAL_APP)
    child = pexpect.spawn(sys.executable, [str(script)], env={**os.environ, "TERM": "xterm-256color"},
                          dimensions=(40, 120), timeout=60)
    child.delaybeforesend = None
    child.expect(rb"done")
    drain(child, 1.0)
    xs = [key_latency(child, b"j" if i % 2 == 0 else b"k") for i in range(keys)]
    child.send(b"q")
    child.expect(pexpect.EOF, timeout=60)
    child.close()
    return xs


def report(name: str, xs: list[float]) -> None:
    xs = sorted(xs)
    p95 = xs[min(len(xs) - 1, int(0.95 * len(xs)))]
    print(f"keypress to screen, {name}: median {statistics.median(xs) * 1000:.1f} ms, "
          f"p95 {p95 * 1000:.1f} ms, max {xs[-1] * 1000:.1f} ms over {len(xs)} keys  (target < 50 ms)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=200_000)
    ap.add_argument("--keys", type=int, default=40)
    ap.add_argument("--corpus", type=Path, help="open this corpus (copied first) instead of a generated one, "
                                                "e.g. the ALFRED queue from `tage import alfred`")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        corpus = Path(tmp) / "bench-corpus"
        t = time.perf_counter()
        if args.corpus:
            import shutil

            shutil.copytree(args.corpus, corpus)
            what = f"copied {args.corpus}"
        else:
            write_corpus(corpus, generate(args.n), name="bench")
            what = f"generated {args.n:,} instructions"
        size = sum(f.stat().st_size for f in corpus.iterdir())
        print(f"{what} ({size / 1e6:.1f} MB) in {time.perf_counter() - t:.1f} s")
        opened = open_in_process(corpus)
        print(f"open in-process (index lines, scan statuses, journal): {opened * 1000:.0f} ms  (target < 2000 ms)")
        first, lat = pty_session(corpus, args.keys, edits=not args.corpus)
        print(f"process start to first screen in a pty (Python + Textual start-up included): {first * 1000:.0f} ms")
        for name, xs in lat.items():
            if xs:
                report(name, xs)
        report("baseline: minimal Textual app, same terminal", minimal_baseline(Path(tmp), args.keys))
        print(f"(load average while measuring: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs)")


if __name__ == "__main__":
    main()
