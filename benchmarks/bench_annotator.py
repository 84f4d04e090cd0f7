"""How fast `tage annotate` opens a big queue, answers a key, and saves.

    PYTHONPATH=. python benchmarks/bench_annotator.py [--n 200000] [--keys 40] [--parts open,keys,save]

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
6. Saving (``--parts save``): in-process, the first save after one edit (it cuts the edited 45 MB file into
   ~1 MB shards) and the next save after one edit (one shard and the manifest); in the pty, the token-cursor
   latency while such a save runs in its worker thread; and quitting without changes, checked by every
   file's mtime, size and sha256 before and after (the session's lock file aside).
The CPU's flags that matter for the figures (avx512, amx) are printed first.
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
sys.path.insert(0, str(ROOT / "tests"))  # _annotator_helpers.files_state: what "writes nothing" is checked by

from tage_data.corpus import write_corpus  # noqa: E402
from tage_data.model import Argument, Instruction, Span, Status, Task, tokenize  # noqa: E402

from _annotator_helpers import files_state  # noqa: E402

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
                                   "d on a valid instruction (an edit: journal write + fsync first, then the next "
                                   "instruction drawn)": []}
    for i in range(keys):
        out["queue j/k"].append(latency(b"j" if i % 2 == 0 else b"k"))
    child.send(b"\r")
    quiet(1.0)
    for i in range(keys):
        out["token cursor right/left"].append(latency(b"\x1b[C" if i % 2 == 0 else b"\x1b[D"))
    out["n (next instruction: draw tokens, tree, findings)"] = []
    for i in range(keys):
        out["n (next instruction: draw tokens, tree, findings)"].append(latency(b"n" if i % 2 == 0 else b"p"))
    for i in range(keys if edits else 0):  # 'd' on an unannotated instruction asks for confirmation instead
        # d marks done and moves on to the next instruction (unannotated here): p comes back to a valid one
        out["d on a valid instruction (an edit: journal write + fsync first, then the next instruction drawn)"].append(
            latency(b"d"))
        child.send(b"p")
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


def cpu_flags() -> str:
    try:
        flags = next(line for line in open("/proc/cpuinfo") if line.startswith("flags")).split(":", 1)[1].split()
    except (OSError, StopIteration):
        return "unknown"
    wanted = sorted({f for f in flags if f.startswith(("avx512", "amx"))} | ({"avx2"} & set(flags)))
    return " ".join(wanted) or "no avx2/avx512/amx"


def save_in_process(corpus: Path) -> None:
    """One edit, save (the first cuts the edited file into shards); one more edit, save again."""
    from annotator.state import AnnotatorState

    state = AnnotatorState.open(corpus, annotator="bench")
    for label, index in (("first save after one edit (cuts the edited file into shards)", 5),
                         ("next save after one edit (one shard + manifest)", 150_001 % len(state.store))):
        state.open_instruction(index)
        state.add_task("Placing")
        t = time.perf_counter()
        state.save()
        took = time.perf_counter() - t
        r = state.last_save
        print(f"save in-process, {label}: {took * 1000:.0f} ms, {r.files_written} files, "
              f"{r.bytes_written / 1e6:.1f} MB written  (target < 1000 ms)")
    state.close()


def save_in_pty(corpus: Path, keys: int, saves: int = 20) -> None:
    """Token-cursor latency while saves run in the background (the first one cuts the 45 MB file into
    shards, the others rewrite one shard), then quitting without changes."""
    import pexpect

    env = {**os.environ, "PYTHONPATH": str(ROOT), "TERM": "xterm-256color"}
    child = pexpect.spawn(sys.executable, ["-m", "tage_data.cli", "annotate", str(corpus), "--annotator", "bench"],
                          env=env, dimensions=(40, 120), timeout=60)
    child.delaybeforesend = None
    child.expect(rb"done [\d,]+/")
    drain(child, 1.0)
    child.send(b"\r")  # the first instruction (done and valid): d re-marks it, an edit, and moves on; p back
    drain(child, 0.5)
    during: dict[str, list[float]] = {"first save (45 MB cut into shards)": [], "later saves (one shard)": []}
    for n in range(saves):
        child.send(b"d")
        drain(child, 0.3)
        child.send(b"p")
        drain(child, 0.3)
        child.send(b"\x13")  # ctrl+s: the save starts in its thread
        seen = b""
        for k in range(keys):
            x, out = key_latency_out(child, b"\x1b[C" if k % 2 == 0 else b"\x1b[D")
            seen += out
            during["first save (45 MB cut into shards)" if n == 0 else "later saves (one shard)"].append(x)
            if b"saved " in seen:
                break
        drain(child, 0.3)
    for what, xs in during.items():
        report(f"token cursor while a save runs, {what}", xs)
    child.send(b"q")
    child.expect(pexpect.EOF, timeout=120)
    child.close()
    before = files_state(corpus.parent)
    child = pexpect.spawn(sys.executable, ["-m", "tage_data.cli", "annotate", str(corpus), "--annotator", "bench"],
                          env=env, dimensions=(40, 120), timeout=60)
    child.expect(rb"done [\d,]+/")
    drain(child, 0.5)
    for k in (b"j", b"j", b"\r", b"\x1b[C", b"\x1b"):  # look around, change nothing
        child.send(k)
        drain(child, 0.2)
    t = time.perf_counter()
    child.send(b"q")
    child.expect(pexpect.EOF, timeout=120)
    quit_took = time.perf_counter() - t
    child.close()
    after = files_state(corpus.parent)
    changed = [k for k in before.keys() | after.keys() if before.get(k) != after.get(k)]
    print(f"quit without changes: {quit_took * 1000:.0f} ms from q to the process's end, {len(changed)} files changed "
          f"or created (lock file aside){': ' + ', '.join(changed) if changed else ''}")


def restore(corpus: Path, pristine: Path) -> None:
    """The corpus as generated again, without a journal."""
    import shutil

    shutil.rmtree(corpus)
    shutil.copytree(pristine, corpus)
    for p in corpus.parent.glob(corpus.name + ".journal*"):
        p.unlink()


def key_latency_out(child, key: bytes) -> tuple[float, bytes]:
    """As key_latency, also returning what the terminal received."""
    import pexpect

    t = time.perf_counter()
    child.send(key)
    out = child.read_nonblocking(65536, timeout=5)
    last = time.perf_counter()
    while True:
        try:
            out += child.read_nonblocking(65536, timeout=0.03)
            last = time.perf_counter()
        except pexpect.TIMEOUT:
            return last - t, out


def report(name: str, xs: list[float]) -> None:
    xs = sorted(xs)
    p95 = xs[min(len(xs) - 1, int(0.95 * len(xs)))]
    print(f"keypress to screen, {name}: median {statistics.median(xs) * 1000:.1f} ms, "
          f"p95 {p95 * 1000:.1f} ms, max {xs[-1] * 1000:.1f} ms over {len(xs)} keys  (target < 50 ms)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=200_000)
    ap.add_argument("--keys", type=int, default=40)
    ap.add_argument("--saves", type=int, default=20, help="saves typed in the pty, each followed by keys until it ends")
    ap.add_argument("--parts", default="open,keys,save", help="comma-separated: open, keys, save")
    ap.add_argument("--corpus", type=Path, help="open this corpus (copied first) instead of a generated one, "
                                                "e.g. the ALFRED queue from `tage import alfred`")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    print(f"CPU flags: {cpu_flags()}; {os.cpu_count()} CPUs")
    with tempfile.TemporaryDirectory() as tmp:
        corpus = Path(tmp) / "queue" / "bench-corpus"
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
        pristine = Path(tmp) / "pristine"
        if "save" in parts:
            import shutil

            shutil.copytree(corpus, pristine)  # the save figures start from the corpus as generated
        if "open" in parts:
            opened = open_in_process(corpus)
            print(f"open in-process (index lines, scan statuses, journal): {opened * 1000:.0f} ms  (target < 2000 ms)")
        if "keys" in parts:
            first, lat = pty_session(corpus, args.keys, edits=not args.corpus)
            print(f"process start to first screen in a pty (Python + Textual start-up included): {first * 1000:.0f} ms")
            for name, xs in lat.items():
                if xs:
                    report(name, xs)
            report("baseline: minimal Textual app, same terminal", minimal_baseline(Path(tmp), args.keys))
        if "save" in parts:
            import shutil

            restore(corpus, pristine)
            save_in_process(corpus)
            restore(corpus, pristine)
            save_in_pty(corpus, args.keys, args.saves)
        print(f"(load average while measuring: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs)")


if __name__ == "__main__":
    main()
