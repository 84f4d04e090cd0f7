"""SIGKILL at random moments loses at most the keystroke in flight.

A driver process (tests/annotator_kill_driver.py) feeds a fixed key sequence to the real app through the
pilot and prints ``ACK n`` once key n has been handled and shown. We kill it with SIGKILL at a random
moment, reopen the corpus exactly as `tage annotate` would (journal replay included), and require the
recovered corpus to equal the reference state after key ``last ACK`` or after the key in flight
(``last ACK + 1``): never older, never something else. The sequence includes saves (ctrl+s) over a corpus
big enough that some kills land inside a save or a journal rotation.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tage_data.corpus import write_corpus
from tage_data.model import Instruction, tokenize

from _annotator_helpers import SENTENCES, plain

pytestmark = pytest.mark.extra("annotator")

ROOT = Path(__file__).resolve().parents[1]
DRIVER = ROOT / "tests" / "annotator_kill_driver.py"

# keys of a realistic session: tasks, arguments, a modifier, grounding, done, saves, undo/redo, moving on
FAST_KEYS = [
    "enter", "t", *"Pla", "enter", "right", "right", "shift+right", "a", *"Th", "enter",
    "m", *"isColo", "enter", "right", "right", "right", "a", *"Go", "enter", "g", *"shel", "enter",
    "ctrl+s", "d", "n", "t", *"Mot", "enter",
]
KEYS = FAST_KEYS + [  # the soak goes on
    "right", "right", "right", "a", *"Go", "enter",
    "u", "u", "ctrl+r", "ctrl+s", "n", "right", "t", *"Chan", "enter", "x", "u", "p", "down", "x",
    "ctrl+s", "n", "n", "t", *"Sea", "enter", "ctrl+s",
]


def make_corpus(folder: Path, filler: int) -> Path:
    items = [plain(i, t) for i, t in enumerate(SENTENCES)]
    # invented filler so that a save takes long enough to be hit by some kills
    items += [Instruction(id=f"fill/{i:06d}", text=f"move the box number {i} to shelf {i % 7}",
                          tokens=tokenize(f"move the box number {i} to shelf {i % 7}"), split="train")
              for i in range(filler)]
    write_corpus(folder, items, name="kill-test")
    return folder


def env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT), "TAGE_ANNOTATOR": "killer"}


def recovered(corpus: Path) -> list[str]:
    sys.path.insert(0, str(ROOT / "tests"))
    from annotator_kill_driver import snapshot
    from annotator.state import AnnotatorState

    state = AnnotatorState.open(corpus, annotator="killer")
    try:
        return snapshot(state)
    finally:
        state.close()


def reference(tmp: Path, filler: int, keys_file: Path, n_keys: int) -> list[list[str]]:
    corpus = make_corpus(tmp / "reference", filler)
    out = tmp / "reference.jsonl"
    subprocess.run([sys.executable, str(DRIVER), str(corpus), str(keys_file), "--reference", str(out)],
                   env=env(), check=True, capture_output=True, timeout=300)
    states = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(states) == n_keys + 1
    return states


def kill_once(tmp: Path, pristine: Path, keys_file: Path, states: list[list[str]], rng: random.Random,
              run: int) -> tuple[int, bool, bool]:
    """One killed session; returns (last acknowledged key, whether the key in flight was recovered too (it
    changed the corpus and its change survived), whether a save was in progress)."""
    corpus = tmp / f"run{run}"
    shutil.copytree(pristine, corpus)
    target = rng.randint(1, len(states) - 2)  # kill after this key was acknowledged, plus a random delay
    proc = subprocess.Popen([sys.executable, str(DRIVER), str(corpus), str(keys_file)], env=env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    last = -1
    try:
        for line in proc.stdout:
            last = int(line.split()[1])
            if last >= target:
                time.sleep(rng.uniform(0, 0.08))
                break
        proc.send_signal(signal.SIGKILL)
    finally:
        rest, err = proc.communicate(timeout=60)
    for line in rest.splitlines():  # ACKs that were already written when the kill landed
        last = int(line.split()[1])
    assert proc.returncode == -signal.SIGKILL, err[-2000:]
    mid_save = _save_left_something(tmp, corpus)
    got = recovered(corpus)
    matches = [k for k, s in enumerate(states) if s == got]
    assert matches, f"run {run}: the recovered corpus equals no state of the session (last ack {last})"
    assert any(last <= k <= last + 1 for k in matches) or states[last] == got, (
        f"run {run}: recovered state {matches} but key {last} had been acknowledged")
    took_in_flight = last + 1 < len(states) and got == states[last + 1] != states[last]
    return last, took_in_flight, mid_save


def _save_left_something(tmp: Path, corpus: Path) -> bool:
    """Did the kill land inside a save? (a first save's folder beside the corpus, a shard or manifest not yet
    renamed in, or a shard written but not yet listed)"""
    if any(p.name.startswith(f".{corpus.name}.") for p in tmp.iterdir()):
        return True
    from annotator.saving import SHARD_NAME
    from tage_data.corpus import read_manifest

    listed = {f.path for f in read_manifest(corpus).files} if (corpus / "manifest.json").exists() else set()
    for p in corpus.rglob("*"):
        rel = str(p.relative_to(corpus))
        if p.is_file() and (p.name.endswith(".tmp") or (SHARD_NAME.match(rel) and rel not in listed)):
            return True
    return False


def soak(tmp_path: Path, kills: int, filler: int, seed: int, keys: list[str] = KEYS) -> None:
    keys_file = tmp_path / "keys.json"
    keys_file.write_text(json.dumps(keys))
    states = reference(tmp_path, filler, keys_file, len(keys))
    assert states[-1] != states[0]  # the session changes the corpus: the check can fail
    pristine = make_corpus(tmp_path / "pristine", filler)
    rng = random.Random(seed)
    outcomes = [kill_once(tmp_path, pristine, keys_file, states, rng, run) for run in range(kills)]
    in_flight = sum(flight for _, flight, _ in outcomes)
    saves = sum(mid for _, _, mid in outcomes)
    print(f"\n{kills} SIGKILLs: {in_flight} recovered an edit still in flight, {kills - in_flight} exactly the last "
          f"acknowledged state; {saves} landed inside a save; none lost an acknowledged key")


def test_sigkill_loses_at_most_the_keystroke_in_flight_fast(tmp_path):
    # a task, an argument, a modifier, grounding, a save, done, the next instruction and a task there
    soak(tmp_path, kills=3, filler=200, seed=5, keys=FAST_KEYS)


@pytest.mark.slow
def test_sigkill_soak(tmp_path):
    soak(tmp_path, kills=30, filler=20_000, seed=11)
