"""The real `tage annotate` process in a pseudo-terminal: annotate one instruction with the issue's keys,
quit with q, and check the saved corpus."""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

import pytest

from tage_data.model import Span, Status

from _annotator_helpers import make_corpus, saved

pytestmark = pytest.mark.extra("annotator")

pexpect = pytest.importorskip("pexpect")

ROOT = Path(__file__).resolve().parents[1]
RIGHT, SHIFT_RIGHT, ENTER = "\x1b[C", "\x1b[1;2C", "\r"


def settle(child, seconds: float = 0.35) -> None:
    """Let the app handle what was sent (and keep the pty drained)."""
    child.expect([pexpect.TIMEOUT, pexpect.EOF], timeout=seconds)


def send(child, *keys: str) -> None:
    for k in keys:
        child.send(k)
        settle(child, 0.15)
    settle(child)


@contextlib.contextmanager
def annotating(tmp_path: Path, corpus: Path, annotator: str, program: list[str] | None = None, **env_extra):
    """`tage annotate CORPUS` in a 110x32 pty, its queue on screen; on leaving, q and a clean exit (0)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TERM": "xterm-256color", "COLUMNS": "110", "LINES": "32",
           **env_extra}
    program = program or ["-m", "tage_data.cli"]
    child = pexpect.spawn(sys.executable, [*program, "annotate", str(corpus), "--annotator", annotator],
                          env=env, cwd=str(tmp_path), dimensions=(32, 110), encoding="utf-8", timeout=30)
    child.delaybeforesend = None
    try:
        child.expect("done 0/5", timeout=60)  # the queue is on screen
        settle(child)
        yield child
        child.send("q")
        child.expect(pexpect.EOF, timeout=60)
    finally:
        child.close()
    assert child.exitstatus == 0, child.before


def test_annotate_in_a_pty_end_to_end(tmp_path):
    corpus = make_corpus(tmp_path / "corpus")
    with annotating(tmp_path, corpus, "pty-user") as child:
        send(child, "j", "k", ENTER)  # down, up, open "put the red mug on the shelf"
        send(child, "t", "Placing", ENTER)
        send(child, RIGHT, RIGHT, SHIFT_RIGHT, "a", "Theme", ENTER)
        send(child, RIGHT, RIGHT, RIGHT, "a", "Goal", ENTER)
        send(child, "g", "shelf", ENTER)
        send(child, "d")
    ins = saved(corpus)["toy/000"]
    task = ins.tasks[0]
    assert (task.type, task.span) == ("Placing", Span(start=0, end=0))
    assert [(a.type, a.span.start, a.span.end) for a in task.arguments] == [("Theme", 2, 3), ("Goal", 6, 6)]
    assert ins.layer("tage-release@1").tags[6] == "B-shelf"
    assert ins.status is Status.done and ins.annotator == "pty-user"


def slow_pickers_main(delay: float) -> None:
    """Run `tage annotate` with every picker and prompt slow to mount (as on a loaded machine)."""
    import asyncio

    sys.path.insert(0, str(ROOT))
    from annotator.screens.note import PromptScreen
    from annotator.screens.picker import PickerScreen

    def slowed(original):
        async def on_mount(self) -> None:
            await asyncio.sleep(delay)
            original(self)
        return on_mount

    for cls in (PickerScreen, PromptScreen):
        cls.on_mount = slowed(cls.on_mount)
    from tage_data.cli import main

    main()


def test_keys_typed_ahead_of_slow_pickers_in_a_real_terminal(tmp_path):
    """Each picker key, its type name and enter written to the terminal in one burst, the pickers slowed to
    0.4 s: every label is the one typed."""
    corpus = make_corpus(tmp_path / "corpus")
    bursts = [
        ENTER + "t" + "Placing" + ENTER,                       # task on "put"
        RIGHT + RIGHT + "a" + "man" + ENTER,                    # the burst: Manner, not Agent
        "e" + "theme" + ENTER,                                  # retype it
        "m" + "isColour" + ENTER,                               # a modifier
        "g" + "door" + ENTER,                                   # ground "red" as door, not alarm_clock
        "f" + "shelf" + ENTER + "a" + "goal" + ENTER,           # find a token, argument on it
        "r" + "6-6" + ENTER + "coGoal" + ENTER,                 # reuse: two pickers in one burst
        "!" + "which shelf" + ENTER,                            # needs review, with the reason
    ]
    with annotating(tmp_path, corpus, "burst", program=[__file__], TAGE_SLOW_PICKERS="0.4") as child:
        for keys in bursts:
            child.send(keys)  # one write: the whole burst reaches the app before the picker is up
            settle(child, 1.5)
    ins = saved(corpus)["toy/000"]
    assert [t.type for t in ins.tasks] == ["Placing"]
    assert [(a.type, a.span.start) for a in ins.tasks[0].arguments] == [("Theme", 2), ("Goal", 6), ("coGoal", 6)]
    assert [m.type for m in ins.tasks[0].arguments[0].modifiers] == ["isColour"]
    assert ins.layer("tage-release@1").tags[2] == "B-door"
    assert ins.status is Status.needs_review and ins.notes == ("which shelf",)


def test_cli_reports_bad_input_clearly(tmp_path):
    import subprocess

    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "300"}
    flat = lambda text: " ".join(text.split())  # rich may still wrap long paths
    r = subprocess.run([sys.executable, "-m", "tage_data.cli", "annotate", str(tmp_path / "nope")],
                       env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "no such corpus" in flat(r.stderr) and "Traceback" not in r.stderr
    keys = tmp_path / "keys.toml"
    keys.write_text('"instruction.nonsense" = "z"\n')
    make_corpus(tmp_path / "c")
    r = subprocess.run([sys.executable, "-m", "tage_data.cli", "annotate", str(tmp_path / "c"), "--keys", str(keys)],
                       env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "unknown binding id" in flat(r.stderr) and "keys.toml" in flat(r.stderr)


def test_an_unreadable_line_ends_the_session_with_one_clear_error(tmp_path):
    corpus = make_corpus(tmp_path / "corpus")
    data = corpus / "train.jsonl"
    lines = data.read_text().splitlines()
    lines[0] = lines[0][:25]  # a truncated record: the lazy queue meets it when it first draws
    data.write_text("\n".join(lines) + "\n")
    before = data.read_bytes()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TERM": "xterm-256color", "COLUMNS": "110", "LINES": "32"}
    child = pexpect.spawn(sys.executable, ["-m", "tage_data.cli", "annotate", str(corpus)],
                          env=env, cwd=str(tmp_path), dimensions=(32, 110), encoding="utf-8", timeout=60)
    child.expect(pexpect.EOF)
    child.close()
    out = child.before
    assert child.exitstatus == 2
    assert "train.jsonl:1: not a valid instruction" in out and "Traceback" not in out and "saved" not in out
    assert data.read_bytes() == before


if __name__ == "__main__":  # the slowed `tage annotate` of the typed-ahead test
    sys.argv = ["tage", *sys.argv[1:]]
    slow_pickers_main(float(os.environ.get("TAGE_SLOW_PICKERS", "0.4")))
