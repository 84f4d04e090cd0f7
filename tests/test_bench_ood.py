"""benchmarks/bench_ood.py's re-weighting of household test to the release's mix of task types."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("bench_ood", ROOT / "benchmarks" / "bench_ood.py")
bench_ood = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_ood)


def _scores(per_type: dict[str, tuple[int, int, int]]) -> dict:
    """per_task_type as tage_data.scoring writes it, from {type: (tp, pred, gold)} (the same in both layers)."""
    layer = lambda tp, pred, gold: {"tp": tp, "pred": pred, "gold": gold}  # noqa: E731
    return {"per_task_type": {k: {"without_grounding": layer(*v), "with_grounding": layer(*v)}
                              for k, v in per_type.items()}}


def test_the_same_mix_gives_the_plain_micro_f1():
    s = _scores({"picking": (8, 10, 10), "searching": (1, 4, 5)})
    tp, pred, gold = 9, 14, 15
    p, r = tp / pred, tp / gold
    assert bench_ood.reweighted(s, s) == pytest.approx((2 * p * r / (p + r),) * 2)


def test_a_mix_of_mostly_easy_types_scores_what_the_easy_types_score():
    household = _scores({"picking": (9, 10, 10), "searching": (2, 10, 10)})  # half and half
    release = _scores({"picking": (0, 0, 90), "searching": (0, 0, 10)})  # 9 to 1 (only the gold counts matter)
    f1, _ = bench_ood.reweighted(household, release)
    # picking weighs 0.9 / 0.5, searching 0.1 / 0.5: tp 16.2 + 0.4, pred 18 + 2, gold 18 + 2
    assert f1 == pytest.approx(16.6 / 20)
    assert f1 > bench_ood.reweighted(household, household)[0]


def test_types_the_reference_lacks_drop_out():
    household = _scores({"picking": (9, 10, 10), "cutting": (0, 5, 5)})
    release = _scores({"picking": (0, 0, 50)})
    assert bench_ood.reweighted(household, release) == pytest.approx((0.9, 0.9))


def _instruction(id_: str, text: str, language: str | None, tasks: bool = True):
    from tage_data.model import Instruction, Provenance, Span, Task

    tokens = tuple(text.split())
    return Instruction(id=id_, text=text, tokens=tokens, split=language or "train",
                       tasks=(Task(span=Span(start=0, end=0), type="Motion"),) if tasks else (),
                       provenance=Provenance(corpus="huric", extra={"language": language} if language else {}))


def test_the_huric_set_is_the_english_commands_the_release_lacks():
    release = [_instruction("r/1", "go to the kitchen", None)]
    huric = [_instruction("h/1", "Go to the kitchen", "en"),  # in the release (case aside)
             _instruction("h/2", "go to the bedroom", "en"),
             _instruction("h/3", "vai in cucina", "it"),  # Italian: not what an English model is checked on
             _instruction("h/4", "look around", "en", tasks=False)]
    sets = bench_ood.test_sets(release, huric)
    assert [i.id for i in sets["HuRIC not in the release"]] == ["h/2"]


HURIC = ROOT.parent / "shared" / "corpora" / "huric"


@pytest.mark.skipif(not HURIC.exists(), reason="HuRIC is not under ../shared")
def test_the_held_out_huric_split_is_what_the_documented_commands_write(tmp_path):
    import subprocess
    import sys

    from tage_data.corpus import read_instructions
    from tage_data.text import identity_key

    got = bench_ood.huric_split(tmp_path / "bench", HURIC)
    tage = [sys.executable, "-m", "tage_data.cli"]
    for cmd in (["import", "huric", str(HURIC), "-o", str(tmp_path / "en"), "--resolve-pronouns", "-l", "en"],
                ["split", str(tmp_path / "en"), "--ratios", bench_ood.HURIC_RATIOS, "--seed", str(bench_ood.HURIC_SEED),
                 "-o", str(tmp_path / "split")]):
        done = subprocess.run([*tage, *cmd], capture_output=True, text=True, cwd=ROOT)
        assert done.returncode == 0, done.stderr
    for name in ("train.jsonl", "test.jsonl"):
        assert (got / name).read_bytes() == (tmp_path / "split" / name).read_bytes()
    ins = read_instructions(got)
    by = {s: {identity_key(i.text) for i in ins if i.split == s} for s in ("train", "test")}
    assert len(ins) == 656 and {i.split for i in ins} == {"train", "test"} and not by["train"] & by["test"]
