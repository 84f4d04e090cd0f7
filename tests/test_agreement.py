"""tage assign / agree / merge: every figure of a planted perturbation checked by hand, properties of the measures,
the merge's alternatives and validity, the assignment's shares, determinism and growth."""

from __future__ import annotations

import dataclasses
import json
import math
from collections import Counter
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tage_data.agreement.agree import agreement_report
from tage_data.agreement.assign import assign_queue
from tage_data.agreement.measures import cohen_kappa, nominal_alpha
from tage_data.agreement.merge import alternatives_of, merge_corpora, merge_record, support, take_version
from tage_data.corpus import read_instructions, write_corpus, write_jsonl
from tage_data.errors import InputError, TageError
from tage_data.model import Argument, GroundingLayer, Instruction, Modifier, Span, Status, Task
from tage_data.validator import ValidationSummary, validate_paths

from strategies import instructions

REPO = Path(__file__).resolve().parents[1]
HOUSEHOLD = REPO / "corpora" / "household" / "corpus"
VOCAB = "tage-release@1"


# -- a tiny pair of annotators, every difference planted ------------------------------------------------------

def S(a: int, b: int) -> Span:
    return Span(start=a, end=b)


def ins(ident: str, text: str, tasks=(), tags=None, status=Status.done) -> Instruction:
    tokens = tuple(text.split())
    grounding = (GroundingLayer(vocabulary=VOCAB, tags=tuple(tags)),) if tags else ()
    return Instruction(id=ident, text=text, tokens=tokens, tasks=tuple(tasks), grounding=grounding, status=status)


MUG = "pick up the red mug and put it in the sink"  # 11 tokens
RED_MUG = Argument(span=S(3, 4), type="Theme", modifiers=(Modifier(span=S(3, 3), type="isColour"),))
MUG_TAGS = ["O", "O", "O", "B-cup", "I-cup", "O", "O", "O", "O", "O", "B-sink"]


def annotator_a() -> list[Instruction]:
    return [
        ins("t/1", MUG, [Task(span=S(0, 1), type="Picking", arguments=(RED_MUG,)),
                         Task(span=S(6, 6), type="Placing", arguments=(RED_MUG, Argument(span=S(10, 10), type="Goal")))],
            MUG_TAGS),
        ins("t/2", "go to the kitchen", [Task(span=S(0, 0), type="Motion", arguments=(Argument(span=S(3, 3), type="Goal"),))],
            ["O", "O", "O", "B-kitchen"]),
        ins("t/3", "open the fridge",
            [Task(span=S(0, 0), type="Opening", arguments=(Argument(span=S(2, 2), type="Container_portal"),))],
            ["O", "O", "B-fridge"]),
        ins("t/4", "turn left", [Task(span=S(0, 0), type="Rotation", arguments=(Argument(span=S(1, 1), type="Manner"),))]),
        ins("t/5", "stop here", [Task(span=S(0, 0), type="Motion", arguments=(Argument(span=S(1, 1), type="Goal"),))]),
    ]


def annotator_b() -> list[Instruction]:
    a = {i.id: i for i in annotator_a()}
    placing = a["t/1"].tasks[1]
    return [
        # planted 1: the Goal of Placing is "the sink" (9-10), not "sink" (10-10): relaxed still matches
        a["t/1"].model_copy(update={"tasks": (a["t/1"].tasks[0], dataclasses.replace(
            placing, arguments=(RED_MUG, Argument(span=S(9, 10), type="Goal"))))}),
        # planted 2: "kitchen" not grounded (the argument reads unk)
        a["t/2"].model_copy(update={"grounding": (GroundingLayer(vocabulary=VOCAB, tags=("O", "O", "O", "O")),)}),
        # planted 3: the task typed Searching instead of Opening
        a["t/3"].model_copy(update={"tasks": (dataclasses.replace(a["t/3"].tasks[0], type="Searching"),)}),
        # t/4 is not in b; t/5 is, but b has not worked on it yet
        ins("t/5", "stop here", status=Status.todo),
    ]


@pytest.fixture
def pair(tmp_path) -> tuple[Path, Path]:
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    write_jsonl(a, annotator_a())
    write_jsonl(b, annotator_b())
    return a, b


def test_every_figure_of_the_planted_differences(pair):
    r = agreement_report(pair)
    p = r["pairs"][0]
    assert (p["a"], p["b"], p["shared"], p["compared"]) == ("a", "b", 4, 3)  # t/4 only in a, t/5 todo in b
    tiers = p["tiers"]
    # tasks: a {Picking, Placing, Motion, Opening}, b {Picking, Placing, Motion, Searching}: 3 of 4 + 4 match
    assert tiers["task"] == {"f1_exact": 0.75, "f1_relaxed": 0.75, "exact": 3, "relaxed": 3, "a": 4, "b": 4}
    # task-argument: 5 each; Picking/Theme, Placing/Theme, Motion/Goal exact; Placing/Goal 10-10 ~ 9-10 relaxed;
    # Opening/Container_portal vs Searching/Container_portal never (task types differ)
    assert tiers["argument"] == {"f1_exact": 0.6, "f1_relaxed": 0.8, "exact": 3, "relaxed": 4, "a": 5, "b": 5}
    # grounded: as above, but Motion/Goal is kitchen in a and unk in b
    assert tiers["grounded"] == {"f1_exact": 0.4, "f1_relaxed": 0.6, "exact": 2, "relaxed": 3, "a": 5, "b": 5}
    # modifiers: isColour on the red mug, in Picking and in Placing, on both sides
    assert tiers["modifier"] == {"f1_exact": 1.0, "f1_relaxed": 1.0, "exact": 2, "relaxed": 2, "a": 2, "b": 2}

    assert p["per_task_type"]["Picking"]["f1_exact"] == 1.0
    assert p["per_task_type"]["Opening"] == {"f1_exact": 0.0, "f1_relaxed": 0.0, "exact": 0, "relaxed": 0, "a": 1, "b": 0}
    assert p["per_task_type"]["Searching"] == {"f1_exact": 0.0, "f1_relaxed": 0.0, "exact": 0, "relaxed": 0, "a": 0, "b": 1}
    assert p["per_argument_type"]["Theme"]["f1_exact"] == 1.0
    assert p["per_argument_type"]["Goal"] == {"f1_exact": 0.5, "f1_relaxed": 1.0, "exact": 1, "relaxed": 2, "a": 2, "b": 2}
    assert p["per_argument_type"]["Container_portal"]["f1_exact"] == 0.0

    # 18 tokens (11 + 4 + 3), each view with one disagreement (n = 36 values, D_o = 2, alpha = 1 - 35 * 2 / D_e):
    # tasks:     a O13 Picking2 Placing1 Motion1 Opening1, b the same with Searching for Opening
    #            kappa = (17/18 - 175/324) / (1 - 175/324) = 131/149; D_e = 36^2 - (26^2+4^2+2^2+2^2+1+1) = 594
    # arguments: token 9 O in a, Goal in b: a O13 Theme2 Goal2 CP1, b O12 Theme2 Goal3 CP1
    #            kappa = (306 - 167) / (324 - 167) = 139/157; D_e = 1296 - (25^2+4^2+5^2+2^2) = 626
    # grounding: "kitchen" kitchen in a, O in b: a O13 cup2 sink1 kitchen1 fridge1, b O14 cup2 sink1 fridge1
    #            kappa = (306 - 188) / (324 - 188) = 118/136; D_e = 1296 - (27^2+4^2+2^2+1+2^2) = 542
    assert p["tokens"] == 18
    assert p["kappa"] == {"tasks": round(131 / 149, 4), "arguments": round(139 / 157, 4),
                          f"grounding:{VOCAB}": round(118 / 136, 4)}
    assert p["alpha"] == {"tasks": round(1 - 70 / 594, 4), "arguments": round(1 - 70 / 626, 4),
                          f"grounding:{VOCAB}": round(1 - 70 / 542, 4)}
    assert r["overall"]["alpha"] == p["alpha"] and r["overall"]["tiers"] == tiers and r["overall"]["compared"] == 3

    # most serious first: t/3 (a task), t/1 (an argument), t/2 (a grounding only)
    d = r["disagreements"]
    assert d["instructions"] == 3
    assert [e["id"] for e in d["shown"]] == ["t/3", "t/1", "t/2"]
    assert d["shown"][0]["differences"] == {"task": 2, "argument": 2, "grounded": 2, "modifier": 0, "grounding_tokens": 0}
    assert d["shown"][1]["differences"] == {"task": 0, "argument": 2, "grounded": 2, "modifier": 0, "grounding_tokens": 0}
    assert d["shown"][2]["differences"] == {"task": 0, "argument": 0, "grounded": 2, "modifier": 0, "grounding_tokens": 1}
    t3 = d["shown"][0]["versions"]
    assert [(v["name"], Path(v["file"]).name, v["line"]) for v in t3] == [("a", "a.jsonl", 3), ("b", "b.jsonl", 3)]
    assert t3[0]["tasks"] == "0 0 Opening; 2 2 Container_portal"
    assert t3[1]["tasks"] == "0 0 Searching; 2 2 Container_portal"
    assert t3[0]["only_here"] == [{"tier": "task", "item": 'Opening 0-0 "open"'}]  # its arguments not repeated
    t1 = {v["name"]: v["only_here"] for v in d["shown"][1]["versions"]}
    assert t1["b"] == [{"tier": "argument", "item": 'Placing 6-6 "put" → Goal 9-10 "the sink"'}]
    assert r["token_mismatches"] == []


def test_all_statuses_compares_todo_copies_too(pair):
    r = agreement_report(pair, all_statuses=True)
    task = r["pairs"][0]["tiers"]["task"]
    # t/5: a has one Motion task, b (still todo) none
    assert (r["pairs"][0]["compared"], task["a"], task["b"], task["exact"]) == (4, 5, 4, 3)
    assert task["f1_exact"] == round(2 * 3 / 9, 4)


def test_identical_corpora_agree_completely():
    r = agreement_report([HOUSEHOLD, HOUSEHOLD, HOUSEHOLD], names=["x", "y", "z"])
    assert len(r["pairs"]) == 3
    for p in [*r["pairs"], r["overall"]]:
        assert p["compared"] == 225
        for tier in p["tiers"].values():
            assert tier["f1_exact"] == tier["f1_relaxed"] == 1.0
        assert set(p["alpha"].values()) == {1.0}
        assert all(c["f1_exact"] == 1.0 for c in [*p["per_task_type"].values(), *p["per_argument_type"].values()])
    assert all(set(p["kappa"].values()) == {1.0} for p in r["pairs"])
    assert r["disagreements"] == {"instructions": 0, "shown": []}
    for modes in r["matrix"]["f1"].values():
        assert modes["exact"] == [[1.0] * 3] * 3


def test_three_annotators_overall_alpha_uses_every_coder(pair, tmp_path):
    c = tmp_path / "c.jsonl"
    write_jsonl(c, annotator_a())
    r = agreement_report([*pair, c])
    assert [(p["a"], p["b"]) for p in r["pairs"]] == [("a", "b"), ("a", "c"), ("b", "c")]
    assert r["pairs"][1]["tiers"]["task"]["f1_exact"] == 1.0  # c is a copy of a
    # overall counts are the sum over the pairs: tasks a-b 3 of 4+4, a-c 6 of 6+6 (all five instructions, two
    # tasks in t/1), b-c 3 of 4+4
    assert r["overall"]["tiers"]["task"]["exact"] == 3 + 6 + 3
    assert r["overall"]["tiers"]["task"]["f1_exact"] == round(2 * 12 / 28, 4)
    assert r["matrix"]["f1"]["task"]["exact"][0] == [1.0, 0.75, 1.0]
    # the tasks view over a, b, c, one unit per token of every instruction two of them worked on:
    # O 0, Picking 1, Placing 2, Motion 3, Opening 4, Searching 5, Rotation 6; -1 where a coder has no version
    t1, t2 = [1, 1, 0, 0, 0, 0, 2, 0, 0, 0, 0], [3, 0, 0, 0]
    units = np.array([t1 + t2 + [4, 0, 0] + [6, 0] + [3, 0],      # a
                      t1 + t2 + [5, 0, 0] + [-1, -1] + [-1, -1],  # b: no t/4, t/5 still todo
                      t1 + t2 + [4, 0, 0] + [6, 0] + [3, 0]])     # c
    assert r["overall"]["compared"] == 5
    assert r["overall"]["alpha"]["tasks"] == round(_reference_alpha(units), 4)


def test_texts_that_differ_are_listed_not_compared(pair, tmp_path):
    b = [i if i.id != "t/2" else i.model_copy(update={"text": "go to the hall", "tokens": ("go", "to", "the", "hall")})
         for i in annotator_b()]
    write_jsonl(pair[1], b)
    r = agreement_report(pair)
    assert r["pairs"][0]["compared"] == 2
    assert [m["id"] for m in r["token_mismatches"]] == ["t/2"]


def test_a_repeated_id_is_an_error_with_its_place(pair):
    write_jsonl(pair[1], [*annotator_b(), annotator_b()[0]])
    with pytest.raises(InputError) as e:
        agreement_report(pair)
    assert e.value.line == 5 and "occurs twice" in e.value.message


# -- the measures -------------------------------------------------------------------------------------------

def _reference_alpha(codes: np.ndarray) -> float | None:
    import krippendorff

    data = np.where(codes < 0, np.nan, codes).astype(float)
    try:
        with np.errstate(invalid="ignore"):  # 0/0 when only one value is pairable: nan, undefined
            value = krippendorff.alpha(reliability_data=data, level_of_measurement="nominal")
    except ValueError:  # one value only, or no unit with two values: undefined
        return None
    return None if math.isnan(value) else float(value)


@settings(max_examples=150)
@given(st.integers(2, 4).flatmap(lambda k: st.lists(st.lists(st.integers(-1, 4), min_size=k, max_size=k),
                                                      min_size=1, max_size=25)))
def test_alpha_equals_the_krippendorff_package(units):
    codes = np.array(units).T
    expected, got = _reference_alpha(codes), nominal_alpha(codes)
    if expected is None:
        assert got is None
    else:
        assert got is not None and math.isclose(got, expected, rel_tol=1e-9, abs_tol=1e-9)


def test_alpha_of_krippendorffs_textbook_example():
    # Krippendorff (2011), "Computing Krippendorff's alpha-reliability", example C: 4 coders, 12 units,
    # nominal alpha = 0.743
    nan = -1
    data = [[1, 2, 3, 3, 2, 1, 4, 1, 2, nan, nan, nan],
            [1, 2, 3, 3, 2, 2, 4, 1, 2, 5, nan, 3],
            [nan, 3, 3, 3, 2, 3, 4, 2, 2, 5, 1, nan],
            [1, 2, 3, 3, 2, 4, 4, 1, 2, 5, 1, nan]]
    assert round(nominal_alpha(np.array(data)), 3) == 0.743


@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3)), min_size=1, max_size=40))
def test_kappa_is_symmetric_and_one_on_identical_labels(pairs):
    a, b = (np.array(x) for x in zip(*pairs))
    k1, k2 = cohen_kappa(a, b), cohen_kappa(b, a)
    assert (k1 is None and k2 is None) or math.isclose(k1, k2, abs_tol=1e-12)
    same = cohen_kappa(a, a)
    assert same is None if len(set(a)) == 1 else same == 1.0


corpora_of = st.lists(instructions(), min_size=1, max_size=6, unique_by=lambda i: i.id)


@settings(max_examples=40)
@given(corpora_of)
def test_a_corpus_agrees_with_itself(tmp_path_factory, items):
    items = [i.model_copy(update={"status": Status.done}) for i in items]
    path = tmp_path_factory.mktemp("self") / "c.jsonl"
    write_jsonl(path, items)
    p = agreement_report([path, path])["pairs"][0]
    for tier in p["tiers"].values():
        assert tier["f1_exact"] in (None, 1.0) and tier["a"] == tier["b"] == tier["exact"] == tier["relaxed"]
    assert set(p["alpha"].values()) <= {None, 1.0} and set(p["kappa"].values()) <= {None, 1.0}


@settings(max_examples=40)
@given(corpora_of, st.randoms(use_true_random=False))
def test_agreement_is_symmetric_and_relaxed_at_least_exact(tmp_path_factory, items, rnd):
    a = [i.model_copy(update={"status": Status.done}) for i in items]
    b = []
    for i in a:  # drop or retype some tasks, move some argument spans
        tasks = []
        for t in i.tasks:
            if rnd.random() < 0.2:
                continue
            args = tuple(dataclasses.replace(x, span=S(x.span.start, min(x.span.end + 1, len(i.tokens) - 1)))
                         if rnd.random() < 0.3 else x for x in t.arguments)
            tasks.append(dataclasses.replace(t, type="Motion" if rnd.random() < 0.2 else t.type, arguments=args))
        b.append(i.model_copy(update={"tasks": tuple(tasks)}))
    folder = tmp_path_factory.mktemp("sym")
    write_jsonl(folder / "a.jsonl", a)
    write_jsonl(folder / "b.jsonl", b)
    ab = agreement_report([folder / "a.jsonl", folder / "b.jsonl"])["pairs"][0]
    ba = agreement_report([folder / "b.jsonl", folder / "a.jsonl"])["pairs"][0]
    for tier, c in ab["tiers"].items():
        d = ba["tiers"][tier]
        assert (c["f1_exact"], c["f1_relaxed"], c["exact"], c["relaxed"], c["a"], c["b"]) == \
               (d["f1_exact"], d["f1_relaxed"], d["exact"], d["relaxed"], d["b"], d["a"])
        assert c["exact"] <= c["relaxed"] <= min(c["a"], c["b"])
    assert ab["alpha"] == ba["alpha"] and ab["kappa"] == ba["kappa"]


# -- merge -----------------------------------------------------------------------------------------------

def _validate(path: Path) -> ValidationSummary:
    summary = ValidationSummary()
    errors = [f for f in validate_paths([path], summary=summary) if f.severity == "error"]
    assert errors == [], errors
    return summary


def test_merge_agreed_keeps_every_alternative_and_validates(pair, tmp_path):
    out = tmp_path / "merged"
    s = merge_corpora(pair, out, "agreed")
    assert (s.instructions, s.agreed, s.needs_review, s.single, s.unannotated, s.fallback) == (5, 0, 3, 2, 0, 1)
    merged = {i.id: i for i in read_instructions(out)}
    a, b = ({i.id: i for i in f()} for f in (annotator_a, annotator_b))

    t1 = merged["t/1"]  # what both have: Picking and Placing with the red mug; the two Goals differ, so neither
    assert t1.status is Status.needs_review
    assert t1.tasks == (a["t/1"].tasks[0], dataclasses.replace(a["t/1"].tasks[1], arguments=(RED_MUG,)))
    assert t1.grounding == a["t/1"].grounding  # both have the cup and the sink chunks
    assert merge_record(t1)["proposal"] == "agreed elements"
    assert [(x.name, x.instruction.tasks, x.instruction.grounding) for x in alternatives_of(t1)] == \
        [("a", a["t/1"].tasks, a["t/1"].grounding), ("b", b["t/1"].tasks, b["t/1"].grounding)]
    held = support(alternatives_of(t1))["argument"]
    assert held[(("Placing", "Goal"), ((6, 6), (10, 10)))] == ["a"]
    assert held[(("Placing", "Theme"), ((6, 6), (3, 4)))] == ["a", "b"]

    t2 = merged["t/2"]  # the tasks agree; the kitchen chunk is a's only
    assert t2.tasks == a["t/2"].tasks and t2.grounding[0].tags == ("O", "O", "O", "O")
    t3 = merged["t/3"]  # nothing agreed: a's version is proposed rather than an empty one
    assert t3.tasks == a["t/3"].tasks and merge_record(t3)["proposal"] == "version of a (nothing agreed)"
    assert merged["t/4"].tasks == a["t/4"].tasks and merged["t/4"].status is Status.done  # a's alone
    assert merged["t/5"].tasks == a["t/5"].tasks  # b has not worked on it: a's is the only version
    assert merge_record(merged["t/5"])["annotators"] == ["a"]
    assert all("alternatives" not in merge_record(merged[i]) for i in ("t/4", "t/5"))

    resolved = take_version(t3, "b")
    assert resolved.tasks == b["t/3"].tasks and resolved.status is Status.done and merge_record(resolved)["kept"] == "b"
    with pytest.raises(TageError):
        take_version(t3, "zed")
    assert json.loads((out / "merge.json").read_text())["needs_review"] == 3
    _validate(out)


def test_merge_majority_and_prefer(pair, tmp_path):
    c = tmp_path / "c.jsonl"
    write_jsonl(c, annotator_a())
    s = merge_corpora([*pair, c], tmp_path / "maj", "majority")
    merged = {i.id: i for i in read_instructions(tmp_path / "maj")}
    a = {i.id: i for i in annotator_a()}
    # a and c outvote b everywhere
    for ident in ("t/1", "t/2", "t/3"):
        assert (merged[ident].tasks, merged[ident].grounding) == (a[ident].tasks, a[ident].grounding)
        assert merged[ident].status is Status.needs_review
        assert len(alternatives_of(merged[ident])) == 3
    assert merged["t/4"].status is Status.done and s.agreed == 2  # t/4 and t/5: a and c agree, b has none / todo
    merge_corpora(pair, tmp_path / "pref", "prefer=b")
    b = {i.id: i for i in annotator_b()}
    pref = {i.id: i for i in read_instructions(tmp_path / "pref")}
    assert all(pref[i].tasks == b[i].tasks and pref[i].status is Status.needs_review for i in ("t/1", "t/2", "t/3"))
    assert merge_record(pref["t/3"])["proposal"] == "version of b"
    with pytest.raises(TageError, match="not one of the corpora"):
        merge_corpora(pair, tmp_path / "x", "prefer=zed")
    with pytest.raises(TageError, match="unknown --strategy"):
        merge_corpora(pair, tmp_path / "x", "best")
    with pytest.raises(TageError, match="is the input"):
        merge_corpora([tmp_path / "maj", pair[0]], tmp_path / "maj")


@settings(max_examples=60)
@given(st.lists(st.tuples(instructions(), instructions()), min_size=1, max_size=5, unique_by=lambda p: p[0].id))
def test_merge_loses_nothing_and_proposes_only_what_all_have(pairs):
    from tage_data.agreement.elements import tier_items
    from tage_data.agreement.merge import Strategy, merge_instruction

    for x, y in pairs:  # two annotators' versions of one instruction: same id and text, any layers
        x = x.model_copy(update={"status": Status.done})
        y = y.model_copy(update={"id": x.id, "text": x.text, "tokens": x.tokens, "status": Status.done,
                                 "tasks": tuple(t for t in y.tasks if t.span.end < len(x.tokens)
                                                and all(a.span.end < len(x.tokens) for a in t.arguments)),
                                 "grounding": tuple(GroundingLayer(vocabulary=g.vocabulary,
                                                                   tags=(g.tags + ("O",) * len(x.tokens))[:len(x.tokens)])
                                                    for g in y.grounding)})
        merged, outcome = merge_instruction([("x", x), ("y", y)], Strategy("agreed"))
        if outcome == "agreed":
            assert (merged.tasks, merged.status) == (x.tasks, Status.done)
            continue
        assert merged.status is Status.needs_review
        alts = {a.name: a.instruction for a in alternatives_of(merged)}
        assert (alts["x"].tasks, alts["x"].grounding) == (x.tasks, x.grounding)
        assert (alts["y"].tasks, alts["y"].grounding) == (y.tasks, y.grounding)
        if "fallback" not in outcome:
            got = tier_items(merged.tasks, None)
            for version in (x, y):
                have = tier_items(version.tasks, None)
                for tier in (0, 1, 3):  # tasks, arguments, modifiers: every proposed item is in both versions
                    assert not Counter(got[tier]) - Counter(have[tier])


def test_merging_identical_copies_changes_nothing_but_the_record(tmp_path):
    merge_corpora([HOUSEHOLD, HOUSEHOLD], tmp_path / "m", names=["x", "y"])
    before = {i.id: i for i in read_instructions(HOUSEHOLD)}
    for m in read_instructions(tmp_path / "m"):
        o = before[m.id]
        assert (m.tasks, m.grounding, m.status, m.text) == (o.tasks, o.grounding, o.status, o.text)
        assert merge_record(m)["annotators"] == ["x", "y"] and m.annotator == "x,y"


# -- assign ---------------------------------------------------------------------------------------------

def queue_of(n: int, prefix: str = "q") -> list[Instruction]:
    return [ins(f"{prefix}/{i:03d}", f"instruction number {i}", status=Status.todo) for i in range(n)]


def ids_of(folder: Path) -> list[str]:
    return [i.id for i in read_instructions(folder)]


def test_assign_all_mode_shares_and_balance(tmp_path):
    write_corpus(tmp_path / "queue", queue_of(100), name="q")
    s = assign_queue(tmp_path / "queue", ["ana", "ben", "chi"], tmp_path / "out", overlap=0.2, seed=7)
    queues = {n: ids_of(tmp_path / "out" / n) for n in ("ana", "ben", "chi")}
    holders = Counter(i for q in queues.values() for i in q)
    assert len(holders) == 100  # every instruction is assigned
    assert sum(1 for k in holders.values() if k == 3) == 20 and set(holders.values()) == {1, 3}
    # the 80 others dealt evenly: 27, 27, 26 exclusive, each queue in the queue's order
    assert sorted(len(q) for q in queues.values()) == [46, 47, 47]
    assert all(q == sorted(q) for q in queues.values())
    assert s["shared"] == 20
    record = json.loads((tmp_path / "out" / "ana" / "assignment.json").read_text())
    assert record["annotator"] == "ana" and len(record["shared"]) == 20
    assert all(others == ["ben", "chi"] for others in record["shared"].values())
    assert "20 shared" in json.loads((tmp_path / "out" / "ana" / "manifest.json").read_text())["description"]


def test_assign_is_deterministic_and_seeded(tmp_path):
    write_corpus(tmp_path / "queue", queue_of(60), name="q")
    for out, seed in (("x", 1), ("y", 1), ("z", 2)):
        assign_queue(tmp_path / "queue", ["ana", "ben"], tmp_path / out, overlap=0.25, seed=seed)
    read = lambda out: (tmp_path / out / "ana" / "instructions.jsonl").read_bytes()  # noqa: E731
    assert read("x") == read("y") != read("z")


def test_assign_pairs_mode_gives_every_pair_its_share(tmp_path):
    write_corpus(tmp_path / "queue", queue_of(90), name="q")
    assign_queue(tmp_path / "queue", ["ana", "ben", "chi"], tmp_path / "out", overlap=0.2, seed=0, mode="pairs")
    queues = {n: set(ids_of(tmp_path / "out" / n)) for n in ("ana", "ben", "chi")}
    shared = [i for i in set().union(*queues.values()) if sum(i in q for q in queues.values()) > 1]
    assert len(shared) == 18 and all(sum(i in q for q in queues.values()) == 2 for i in shared)
    per_pair = [len(queues[x] & queues[y]) for x, y in combinations(queues, 2)]
    assert per_pair == [6, 6, 6]


def test_assign_grows_without_redealing_and_keeps_the_work(tmp_path):
    write_corpus(tmp_path / "queue", queue_of(50), name="q")
    out = tmp_path / "out"
    assign_queue(tmp_path / "queue", ["ana", "ben"], out, overlap=0.2, seed=3)
    before = {n: ids_of(out / n) for n in ("ana", "ben")}
    # ana works on her first instruction and leaves a journal beside the queues
    work = read_instructions(out / "ana")
    done = work[0].model_copy(update={"status": Status.done, "tasks": (Task(span=S(0, 0), type="Motion"),)})
    write_corpus(out / "ana", [done, *work[1:]], name="q-ana", extra_files=[out / "ana" / "assignment.json"])
    (out / "ana.journal").write_text("journal\n")

    with pytest.raises(TageError, match="already holds an assignment"):
        assign_queue(tmp_path / "queue", ["ana", "ben", "chi"], out, seed=3)
    with pytest.raises(TageError, match="also has ben"):
        assign_queue(tmp_path / "queue", ["ana", "chi"], out, seed=3, keep=out)
    # the queue grows by 10; chi joins
    write_corpus(tmp_path / "queue", queue_of(50) + queue_of(10, "r"), name="q")
    s = assign_queue(tmp_path / "queue", ["ana", "ben", "chi"], out, overlap=0.2, seed=3, keep=out)
    after = {n: ids_of(out / n) for n in ("ana", "ben", "chi")}
    for n in ("ana", "ben"):
        assert after[n][:len(before[n])] == before[n]
        assert all(i.startswith("r/") for i in after[n][len(before[n]):])
    assert read_instructions(out / "ana")[0] == done  # the work was carried, not reset from the queue
    assert (out / "ana.journal").read_text() == "journal\n"
    old_shared = set(before["ana"]) & set(before["ben"])
    new_shared = {i for i in after["chi"] if i.startswith("r/")} & set(after["ana"]) & set(after["ben"])
    assert old_shared <= set(after["chi"]) and len(old_shared) == 10 and len(new_shared) == 2
    assert s["new"] == 10 and s["shared_new"] == 2
    # the newcomer, with the least work, gets the new exclusive instructions first
    assert {i for i in after["chi"] if i.startswith("r/")} == {i for i in ids_of(tmp_path / "queue") if i.startswith("r/")}
    rounds = json.loads((out / "assignment.json").read_text())["rounds"]
    assert [r["annotators"] for r in rounds] == [["ana", "ben"], ["ana", "ben", "chi"]]


@pytest.mark.parametrize("kwargs, match", [
    ({"annotators": ["ana", "b/n"]}, "not usable"),
    ({"annotators": ["ana", "ana"]}, "repeats"),
    ({"overlap": 1.5}, "between 0 and 1"),
    ({"mode": "trio"}, "unknown --overlap-mode"),
    ({"mode": "pairs", "annotators": ["ana"]}, "at least two"),
])
def test_assign_refuses_bad_options(tmp_path, kwargs, match):
    write_corpus(tmp_path / "queue", queue_of(5), name="q")
    args = {"annotators": ["ana", "ben"], **kwargs}
    with pytest.raises(TageError, match=match):
        assign_queue(tmp_path / "queue", args.pop("annotators"), tmp_path / "out", **args)


# -- the commands, and the whole workflow ------------------------------------------------------------------

def test_workflow_assign_annotate_agree_merge_validate(tage, tmp_path):
    gold = {i.id: i for i in read_instructions(HOUSEHOLD)}
    queue = [i.model_copy(update={"tasks": (), "grounding": (), "status": Status.todo}) for i in gold.values()]
    write_corpus(tmp_path / "queue", queue, name="household-queue")
    code, out, err = tage("assign", tmp_path / "queue", "--annotators", "ana,ben", "--overlap", "0.2",
                          "--seed", "5", "-o", tmp_path / "asg")
    assert code == 0, err
    planted = {}
    for name in ("ana", "ben"):  # "annotate": each queue gets the gold, ben's shared ones with planted changes
        folder = tmp_path / "asg" / name
        shared = json.loads((folder / "assignment.json").read_text())["shared"]
        done = []
        for i in read_instructions(folder):
            g = gold[i.id].model_copy(update={"status": Status.done})
            if name == "ben" and i.id in shared and len(planted) < 4 and g.tasks[0].arguments:
                t = g.tasks[0]
                g = g.model_copy(update={"tasks": (dataclasses.replace(t, arguments=t.arguments[1:]), *g.tasks[1:])})
                planted[i.id] = t.arguments[0]
            done.append(g)
        write_corpus(folder, done, name=f"q-{name}", extra_files=[folder / "assignment.json"])
    assert len(planted) == 4
    code, out, err = tage("agree", tmp_path / "asg" / "ana", tmp_path / "asg" / "ben", "--json")
    assert code == 0, err
    report = json.loads(out)
    assert {p["a"] for p in report["pairs"]} == {"ana"} and report["pairs"][0]["compared"] == 45
    assert {d["id"] for d in report["disagreements"]["shown"]} == set(planted)
    for d in report["disagreements"]["shown"]:
        ana = next(v for v in d["versions"] if v["name"] == "ana")
        assert [x["tier"] for x in ana["only_here"]] == ["argument"]  # exactly the dropped argument
        assert not next(v for v in d["versions"] if v["name"] == "ben")["only_here"]
    code, out, err = tage("merge", tmp_path / "asg" / "ana", tmp_path / "asg" / "ben", "-o", tmp_path / "merged")
    assert code == 0, err
    merged = read_instructions(tmp_path / "merged")
    assert len(merged) == 225
    assert {i.id for i in merged if i.status is Status.needs_review} == set(planted)
    code, out, err = tage("validate", tmp_path / "merged")
    assert code == 0, out + err


def test_agree_command_errors_and_png(tage, pair, tmp_path):
    code, out, err = tage("agree", pair[0])
    assert code == 2 and "at least two corpora" in err
    code, out, err = tage("agree", *pair, "--names", "x")
    assert code == 2 and "1 names for 2 corpora" in err
    code, out, err = tage("agree", *pair, "--show", "1")
    assert code == 0 and "3 instructions with a disagreement" in out and "t/3" in out
    pytest.importorskip("matplotlib")
    code, out, err = tage("agree", *pair, "--png", tmp_path / "agree.png", "--json")
    assert code == 0, err
    assert (tmp_path / "agree.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
