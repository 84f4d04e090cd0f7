"""benchmarks/active_learning.py: which instructions each round adds, which rounds may start, reuse of finished
rounds, the short schedule and the table. The training itself is tage_model's (tests/test_model.py)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from tage_data.corpus import write_jsonl
from tage_data.model import Instruction

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("active_learning", ROOT / "benchmarks" / "active_learning.py")
al = importlib.util.module_from_spec(_spec)
sys.modules["active_learning"] = al  # dataclasses look their module up there
_spec.loader.exec_module(al)


def _settings(tmp_path: Path, n: int = 30, **kw) -> "al.Settings":
    corpus = tmp_path / "corpus.jsonl"
    write_jsonl(corpus, [Instruction(id=f"x/{i:02d}", text=f"go to room {i}", tokens=("go", "to", "room", str(i)),
                                     split="train" if i < n else "dev") for i in range(n + 5)])
    return al.Settings(corpus=str(corpus), out=str(tmp_path / "out"), **{"start": 10, "step": 5, "rounds": 3, **kw})


def _finish(s, r, f1: float = 0.5, f1_grounded: float = 0.4) -> None:
    folder = s.folder(r)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / al.RESULT).write_text(json.dumps({"seed": r.seed, "strategy": r.strategy, "size": r.size,
                                                "test": {"f1": f1, "f1_grounded": f1_grounded}}))


def test_lowest_confidence_takes_the_lowest_scores_ties_in_the_shuffles_order():
    scores = {"a": 0.9, "b": 0.0, "c": 0.3, "d": 0.0, "e": 0.1}
    assert al.lowest_confidence(scores, 3, tiebreak=["e", "d", "c", "b", "a"]) == ["d", "b", "e"]
    assert al.lowest_confidence(scores, 3, tiebreak=["b", "d", "a", "c", "e"]) == ["b", "d", "e"]
    assert al.lowest_confidence(scores, 10, tiebreak="abcde") == ["b", "d", "e", "c", "a"]


def test_start_and_random_rounds_are_nested_draws_of_the_train_split(tmp_path):
    s = _settings(tmp_path, seeds=[13, 14])
    ids = {}
    for r in al.plan(s):
        if r.strategy != al.UNCERTAINTY:
            s.folder(r).mkdir(parents=True)
            ids[r] = al.choose(r, s, log=print)["ids"]
    start = ids[al.Round(13, al.START, 10)]
    assert len(start) == len(set(start)) == 10 and all(int(i[2:]) < 30 for i in start)  # train only
    assert start != ids[al.Round(14, al.START, 10)]  # each seed its own draw
    last = ids[al.Round(13, al.RANDOM, 25)]
    assert len(set(last)) == 25 and all(int(i[2:]) < 30 for i in last)
    for small, big in ((10, 15), (15, 20), (20, 25)):
        a = ids[al.Round(13, al.START if small == 10 else al.RANDOM, small)]
        assert ids[al.Round(13, al.RANDOM, big)][:small] == a  # nested: each round adds to the one before
    # chosen once: the saved choice is what a second run reads
    assert al.choose(al.Round(13, al.START, 10), s, log=print)["ids"] == start


def test_an_uncertainty_round_waits_for_the_round_before_it(tmp_path):
    s = _settings(tmp_path, seeds=[13])
    rounds = al.plan(s)
    assert len(rounds) == 1 + 2 * 3
    start, u15, u20 = al.Round(13, al.START, 10), al.Round(13, al.UNCERTAINTY, 15), al.Round(13, al.UNCERTAINTY, 20)
    assert al.previous(u15, s) == start and al.previous(u20, s) == u15
    ready = al.next_rounds(rounds, set(), s)
    assert ready[0] == start and u15 not in ready  # the chain first; then the random rounds, largest first
    assert [r.size for r in ready[1:]] == [25, 20, 15] and {r.strategy for r in ready[1:]} == {al.RANDOM}
    _finish(s, start)
    ready = al.next_rounds(rounds, set(), s)
    assert ready[0] == u15 and u20 not in ready and start not in ready  # a finished round is not run again
    assert u15 not in al.next_rounds(rounds, {u15}, s)  # nor one that is running


def test_a_finished_round_is_reused_as_it_is(tmp_path):
    s = _settings(tmp_path)
    r = al.Round(13, al.RANDOM, 20)
    _finish(s, r, f1=0.61)
    s.corpus = str(tmp_path / "gone")  # nothing is read, chosen or trained again
    assert al.run_round(r, s)["test"]["f1"] == 0.61


def test_the_short_schedule_makes_at_least_min_steps():
    assert al.short_schedule(100, 16, epochs=6, min_steps=150, warmup_share=0.06) == (22, 9)  # 7 batches an epoch
    assert al.short_schedule(500, 16, epochs=6, min_steps=150, warmup_share=0.06) == (6, 12)  # 32 batches: epochs rule
    assert al.short_schedule(100, 16, epochs=6, min_steps=0, warmup_share=0.0) == (6, 1)


def test_the_table_pairs_the_seeds_and_counts_round_0_for_both_strategies(tmp_path):
    s = _settings(tmp_path, seeds=[13, 14])
    for seed, base in ((13, 0.30), (14, 0.40)):
        _finish(s, al.Round(seed, al.START, 10), f1=base, f1_grounded=base - 0.1)
        _finish(s, al.Round(seed, al.RANDOM, 15), f1=base + 0.10, f1_grounded=base)
    _finish(s, al.Round(13, al.UNCERTAINTY, 15), f1=0.45, f1_grounded=0.25)  # seed 14's is not done yet
    rows = al.table(al.collect(s))
    assert [r["size"] for r in rows] == [10, 15]
    assert rows[0]["f1"] == {"random": [0.30, 0.40], "uncertainty": [0.30, 0.40], "difference": [0.0, 0.0],
                             "seeds": [13, 14]}
    assert rows[1]["f1"]["difference"] == [0.05] and rows[1]["f1"]["seeds"] == [13]
    assert rows[1]["f1_grounded"]["difference"] == [-0.05]  # 0.25 against 0.30
    assert al.mean_sd([0.1, 0.3]) == "0.200 ± 0.141" and al.mean_sd([0.5]) == "0.500 (n=1)" and al.mean_sd([]) == "-"


def test_rounds_made_another_way_are_not_mixed_in(tmp_path):
    s = _settings(tmp_path)
    Path(s.out).mkdir(parents=True)
    (Path(s.out) / "settings.json").write_text(json.dumps({**al.asdict(s), "epochs": 3}))
    with pytest.raises(SystemExit) as e:
        al.main(["--corpus", s.corpus, "--out", s.out, "--start", "10", "--step", "5", "--epochs", "4"])
    assert e.value.code == 2
