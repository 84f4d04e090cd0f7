"""tage split: placement, leakage, determinism, stable growth, overlap ceiling, report, and the tagE release."""

from __future__ import annotations

import importlib.util
import json
import random
import sys
from collections import Counter, defaultdict
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tage_data.corpus import read_instructions, write_corpus
from tage_data.errors import TageError
from tage_data.model import Instruction, Provenance, Span, Task
from tage_data.splitting import (FeatureBuilder, SplitOptions, parse_ceilings, parse_split_spec, split_corpus,
                                 split_features)
from tage_data.splitting.features import group_of, normalised_words
from tage_data.splitting.overlap import NeighbourIndex, hoeffding, measure_split

REPO = Path(__file__).resolve().parents[1]
RELEASE = REPO / ".." / "shared" / "corpora" / "tage-release"
TYPES = ("Motion", "Picking", "Placing", "Rotation", "Bringing", "Opening")
WORDS = ("go", "to", "the", "kitchen", "pick", "up", "red", "cup", "Cup.", "table", "turn", "left", "open", "door")


# -- helpers -------------------------------------------------------------------------------------------------

def make(i: int, words: list[str], types: list[str], trial: int | None = None, corpus: str = "synthetic") -> Instruction:
    tokens = tuple(words)
    tasks = tuple(Task(span=Span(start=0, end=0), type=t) for t in types)
    extra = {"trial": f"T{trial}"} if trial is not None else {}
    return Instruction(id=f"{corpus}/{i:05d}", text=" ".join(tokens), tokens=tokens, tasks=tasks,
                       provenance=Provenance(corpus=corpus, extra=extra))


instruction_specs = st.tuples(
    st.lists(st.sampled_from(WORDS), min_size=1, max_size=5),
    st.lists(st.sampled_from(TYPES), min_size=0, max_size=3, unique=True),
    st.one_of(st.none(), st.integers(0, 6)),
)
corpora = st.lists(instruction_specs, min_size=1, max_size=60).map(
    lambda specs: [make(i, *spec) for i, spec in enumerate(specs)])
spec_strings = st.sampled_from(["0.6,0.1,0.3", "0.5,0.5", "train=0.7,test=0.3", "0.25,0.25,0.25,0.25"])


def features_of(instructions, kept=None):
    b = FeatureBuilder()
    for ins in instructions:
        b.add(ins, (kept or {}).get(ins.id, -1))
    return b.build()


def assign(instructions, spec: str, seed: int, kept=None, **kw):
    four_unnamed = "=" not in spec and len(spec.split(",")) == 4
    s = parse_split_spec(spec, "a,b,c,d" if four_unnamed else None)
    f = features_of(instructions, kept)
    return s, split_features(f, s.names, s.counts_for(len(f)), seed=seed, **kw)


def leakage_keys(ins: Instruction) -> list[str]:
    """The texts and groups that must not straddle, computed from the instruction itself."""
    keys = []
    words = normalised_words(ins.tokens)
    if words:
        keys.append("text:" + " ".join(words))
    g = group_of(ins)
    if g:
        keys.append("group:" + g)
    return keys


def assert_no_straddling(instructions, splits) -> None:
    where: dict[str, set] = defaultdict(set)
    for ins, s in zip(instructions, splits):
        for key in leakage_keys(ins):
            where[key].add(s)
    bad = {k: v for k, v in where.items() if len(v) > 1}
    assert not bad, f"straddling: {bad}"


# -- properties ----------------------------------------------------------------------------------------------

@settings(max_examples=60, deadline=None)
@given(corpora, spec_strings, st.integers(0, 10_000))
def test_every_instruction_placed_once_and_groups_never_straddle(instructions, spec, seed):
    s, result = assign(instructions, spec, seed)
    assert len(result.assignment) == len(instructions)
    assert all(0 <= j < len(s.names) for j in result.assignment)
    assert_no_straddling(instructions, result.assignment)
    assert result.report["leakage"]["straddling_links"] == 0
    assert sum(x["instructions"] for x in result.report["splits"]) == len(instructions)


@settings(max_examples=40, deadline=None)
@given(corpora, spec_strings, st.integers(0, 10_000))
def test_same_seed_same_split(instructions, spec, seed):
    _, a = assign(instructions, spec, seed)
    _, b = assign(instructions, spec, seed)
    assert a.assignment == b.assignment
    assert json.dumps(a.report, sort_keys=True) == json.dumps(b.report, sort_keys=True)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.lists(st.sampled_from(TYPES), min_size=1, max_size=2, unique=True)),
                min_size=1, max_size=80), spec_strings, st.integers(0, 1000))
def test_sizes_exact_when_every_instruction_is_its_own_unit(types, spec, seed):
    instructions = [make(i, [f"w{i}"], list(t)) for i, (t,) in enumerate(types)]
    s, result = assign(instructions, spec, seed)
    assert [x["instructions"] for x in result.report["splits"]] == list(s.counts_for(len(instructions)))


@settings(max_examples=40, deadline=None)
@given(corpora, corpora, st.integers(0, 1000), st.integers(0, 1000), st.data())
def test_keep_never_moves_kept_instructions(old, extra, seed1, seed2, data):
    _, first = assign(old, "0.6,0.1,0.3", seed1)
    names = ("train", "dev", "test")
    # the corpus grows (new ids), and may lose some of the old instructions
    survivors = [ins for ins in old if data.draw(st.booleans(), label=f"keep {ins.id}") or len(old) == 1]
    grown = survivors + [ins.model_copy(update={"id": f"new/{i}"}) for i, ins in enumerate(extra)]
    kept = {ins.id: j for ins, j in zip(old, first.assignment)}
    _, second = assign(grown, "0.6,0.1,0.3", seed2, kept=kept)
    for ins, j in zip(grown, second.assignment):
        if ins.id in kept:
            assert j == kept[ins.id], f"{ins.id} moved from {names[kept[ins.id]]} to {names[j]}"
    # new instructions joining a kept text or group follow it (unless the kept data already straddled)
    if second.report["leakage"]["straddling_kept_units"] == 0:
        assert_no_straddling(grown, second.assignment)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.frozensets(st.integers(0, 15), max_size=8), min_size=2, max_size=40), st.integers(0, 100))
def test_nearest_neighbour_search_is_exact(sets, seed):
    tokens = [tuple(sorted(s)) for s in sets]
    rng = random.Random(seed)
    split_of = [rng.randrange(2) for _ in tokens]
    unit_of = [i // 2 for i in range(len(tokens))]
    engines = [NeighbourIndex(tokens, 16, split_of, unit_of, engine="python")]
    if importlib.util.find_spec("numpy") is not None:  # the vectorised engine is optional
        engines.append(NeighbourIndex(tokens, 16, split_of, unit_of, engine="numpy"))

    def jac(a, b):
        return len(set(a) & set(b)) / len(set(a) | set(b)) if a else 0.0

    for i, q in enumerate(tokens):
        brute = max((jac(q, t) for t, j in zip(tokens, split_of) if j != split_of[i]), default=0.0)
        brute_unit = max((jac(q, t) for c, (t, j) in enumerate(zip(tokens, split_of))
                          if j != split_of[i] and unit_of[c] != unit_of[i]), default=0.0)
        for index in engines:  # both engines give exactly the brute-force value
            assert index.nearest(q, split_of[i]) == brute
            assert index.nearest(q, split_of[i], unit_of[i]) == brute_unit


def test_sampled_nn_jaccard_is_within_its_bound():
    rng = random.Random(7)
    tokens = [tuple(sorted(rng.sample(range(300), rng.randint(3, 9)))) for _ in range(6000)]
    split_of = [0 if i % 3 else 1 for i in range(len(tokens))]
    index = NeighbourIndex(tokens, 300, split_of)
    exact = measure_split(1, "test", tokens, split_of, 2, index, seed=0, exact_limit=10**9)
    sampled = measure_split(1, "test", tokens, split_of, 2, index, seed=0, exact_limit=500, sample=500)
    assert exact.nn_error == 0 and exact.nn_sampled == 2000
    assert sampled.nn_sampled == 500 and sampled.nn_error == pytest.approx(hoeffding(500))
    assert abs(sampled.nn_jaccard - exact.nn_jaccard) <= sampled.nn_error
    assert sampled.type_coverage == exact.type_coverage


# -- the ceiling -----------------------------------------------------------------------------------------------

def overlap_corpus(n=400, seed=1, measure="nn-jaccard"):
    """Instructions that are near-copies of each other, and lexically unique ones, all of one label set."""
    rng = random.Random(seed)
    out = []
    for i in range(n):
        if measure == "nn-jaccard":  # half near-copies, half unique: the unique ones lower the NN similarity
            words = (["pick", "up", "the", rng.choice(["red", "blue"]), "cup", f"x{i}"] if i % 2
                     else [f"u{i}a", f"u{i}b", f"u{i}c", "cup"])
        else:  # a tenth carry a word of their own: moving them into test lowers its type coverage
            words = [f"u{i}", "go", "the"] if i % 10 == 0 else ["pick", "up", "the", f"c{i % 20}", f"d{i // 20}", "cup"]
        out.append(make(i, words, ["Picking"]))
    return out


@pytest.mark.parametrize("measure", ["nn-jaccard", "type-coverage"])
def test_ceiling_is_met_by_moving_units_without_touching_balance(measure):
    instructions = overlap_corpus(measure=measure)
    _, free = assign(instructions, "0.7,0.3", 3, measure=measure)
    before = next(o for o in free.report["overlap"]["splits"] if o["split"] == "test")
    key = measure.replace("-", "_")
    ceiling = round(before[key] - 0.15, 3)
    _, capped = assign(instructions, "0.7,0.3", 3, measure=measure, ceilings={"test": ceiling})
    (repair,) = capped.report["overlap"]["ceilings"]
    after = next(o for o in capped.report["overlap"]["splits"] if o["split"] == "test")
    assert repair["met"] and repair["swaps"] > 0
    assert after[key] <= ceiling < before[key]
    # swapped units have equal signatures: sizes and label counts are exactly those of the uncapped split
    assert capped.report["splits"] == free.report["splits"]
    assert [e["splits"] for e in capped.report["labels"]] == [e["splits"] for e in free.report["labels"]]
    assert_no_straddling(instructions, capped.assignment)


def test_unreachable_ceiling_is_reported_with_the_miss():
    instructions = overlap_corpus(200)
    _, r = assign(instructions, "0.7,0.3", 0, ceilings={"test": 0.0})
    (repair,) = r.report["overlap"]["ceilings"]
    assert not repair["met"]
    assert repair["missed_by"] == pytest.approx(repair["after"]) and repair["after"] > 0


# -- options --------------------------------------------------------------------------------------------------

def test_spec_parsing():
    assert parse_split_spec("0.6,0.1,0.3").names == ("train", "dev", "test")
    s = parse_split_spec("1180,182,580")
    assert s.counts == (1180, 182, 580) and s.counts_for(1942) == (1180, 182, 580)
    s = parse_split_spec("a=0.5,b=0.25,c=0.25")
    assert s.names == ("a", "b", "c") and s.counts_for(10) == (5, 3, 2)
    assert parse_split_spec("0.6,0.1,0.3", "x,y,z").names == ("x", "y", "z")
    assert sum(parse_split_spec("0.6,0.1,0.3").counts_for(1001)) == 1001
    for bad, names in [("0.6,0.1", None), ("0.5,0.5", "a,b,c"), ("a=0.5,0.5", None), ("0.5,x", None),
                       ("0.5,0.5", "a,a"), ("1,2,3,4", None), ("0.5,0.5", "a,b/c"), ("0.6,,0.4", None),
                       ("0.6,0.4,", None), ("0.5,0.5", "a,,b"), ("0.5,0.3,0.2", "a,,b")]:
        with pytest.raises(TageError):
            parse_split_spec(bad, names)
    with pytest.raises(TageError):
        parse_split_spec("1180,182,580").counts_for(1000)
    assert parse_ceilings(["test=0.6", "dev=0.7"], ("train", "dev", "test")) == {"test": 0.6, "dev": 0.7}
    for bad in ["test", "val=0.5", "test=1.5", "test=x"]:
        with pytest.raises(TageError):
            parse_ceilings([bad], ("train", "dev", "test"))


def test_groups_come_from_provenance():
    a = make(0, ["go"], [], trial=3, corpus="alfred")
    assert group_of(a) == "alfred|trial=T3"
    b = Instruction(id="h/1", text="go", tokens=("go",),
                    provenance=Provenance(corpus="huric", original_id="S4R/12", extra={"example_id": "12"}))
    assert group_of(b) == "huric|example_id=12"
    c = Instruction(id="h/2", text="go", tokens=("go",), provenance=Provenance(corpus="huric", original_id="7"))
    assert group_of(c) == "huric|original_id=7"
    assert group_of(Instruction(id="x", text="go", tokens=("go",))) is None
    assert normalised_words(["Pick", "UP", "the", "cup.", "--"]) == ["pick", "up", "the", "cup"]


# -- files and the command line ----------------------------------------------------------------------------

@pytest.fixture
def small_corpus(tmp_path):
    rng = random.Random(0)
    instructions = [make(i, rng.sample(WORDS, 4), rng.sample(TYPES, rng.randint(1, 2)),
                         trial=rng.randrange(40) if i % 3 == 0 else None) for i in range(300)]
    path = tmp_path / "corpus"
    write_corpus(path, instructions, name="small")
    return path, instructions


def tree_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_cli_output_is_byte_identical_and_complete(small_corpus, tmp_path, tage):
    path, instructions = small_corpus
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        code, _, err = tage("split", path, "--ratios", "0.6,0.1,0.3", "--seed", "9",
                                "-o", out, "--max-overlap", "test=0.9")
        assert code == 0, err
    assert tree_bytes(outs[0]) == tree_bytes(outs[1])
    written = read_instructions(outs[0])
    assert sorted(i.id for i in written) == sorted(i.id for i in instructions)
    assert Counter(i.split for i in written) == {"train": 180, "dev": 30, "test": 90}
    by_id = {i.id: i for i in written}
    assert_no_straddling(instructions, [by_id[i.id].split for i in instructions])
    # everything but the split field is untouched
    for ins in instructions:
        assert by_id[ins.id].model_copy(update={"split": None}) == ins.model_copy(update={"split": None})
    code, _, _ = tage("split", path, "--seed", "10", "-o", tmp_path / "c")
    assert code == 0 and tree_bytes(tmp_path / "c") != tree_bytes(outs[0])


def test_cli_keep_json_and_plot(small_corpus, tmp_path, tage):
    path, instructions = small_corpus
    first = tmp_path / "v1"
    assert tage("split", path, "-o", first, "--seed", "1")[0] == 0
    old = {i.id: i.split for i in read_instructions(first)}
    grown = instructions[20:] + [make(1000 + i, ["fresh", f"w{i}"], ["Motion"]) for i in range(100)]
    write_corpus(tmp_path / "grown", grown, name="small")
    code, out, err = tage("split", tmp_path / "grown", "--keep", first, "-o",
                              tmp_path / "v2", "--seed", "2", "--json", "--plot", tmp_path / "p.png")
    assert code == 0, err
    report = json.loads(out)
    assert report["kept"] == {"path": str(first), "requested": 300, "found": 280, "missing_from_corpus": 20}
    new = {i.id: i.split for i in read_instructions(tmp_path / "v2")}
    assert all(new[i] == s for i, s in old.items() if i in new)
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert {lab["label"] for lab in report["labels"]} >= {"task:Motion", "tasks:single", "tasks:multi"}


def test_cli_bad_input_exits_2_with_a_clear_message(small_corpus, tmp_path, tage):
    path, _ = small_corpus
    cases = [
        (["--ratios", "0.6,0.2,0.3"], "add up to"),
        (["--ratios", "100,100,50"], "300 instructions"),
        (["--max-overlap", "validation=0.5"], "not a split"),
        (["--measure", "cosine"], "'type-coverage'"),  # typer checks the choice and lists them
        (["--ratios", "0.6,,0.4"], "item 2 of 3 is empty"),
        (["--names", "a,,b", "--ratios", "0.5,0.3,0.2"], "--names"),
        (["--stratify", "tasks,colour"], "unknown stratification"),
    ]
    for args, words in cases:
        code, _, err = tage("split", path, "-o", tmp_path / "x", *args)
        assert code == 2 and words in err, (args, err)
    (tmp_path / "broken.jsonl").write_text('{"id": "a", "text": "go", "tokens": ["go"]}\n{"id": 3}\n')
    code, _, err = tage("split", tmp_path / "broken.jsonl", "-o", tmp_path / "y")
    assert code == 2 and "broken.jsonl:2" in err
    renamed = tmp_path / "renamed"
    write_corpus(renamed, [i.model_copy(update={"split": "validation"}) for i in read_instructions(path)], name="r")
    code, _, err = tage("split", path, "-o", tmp_path / "z", "--keep", renamed)
    assert code == 2 and "validation" in err
    assert not (tmp_path / "x").exists() and not (tmp_path / "z").exists()


def test_cli_missed_ceiling_exits_1_and_says_by_how_much(small_corpus, tmp_path, tage):
    path, _ = small_corpus
    code, _, err = tage("split", path, "-o", tmp_path / "o", "--max-overlap", "test=0.01")
    assert code == 1 and "missed by" in err
    assert (tmp_path / "o" / "manifest.json").exists()


# -- the tagE release ----------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def release_corpus(tmp_path_factory):
    if not (RELEASE / "data" / "train.csv").exists():
        pytest.skip("../shared/corpora/tage-release is absent")
    from tage_data.converters.release import import_release

    out = tmp_path_factory.mktemp("release") / "corpus"
    import_release(RELEASE, out)
    return out


@pytest.mark.shared
def test_release_with_the_papers_proportions(release_corpus, tmp_path):
    """Pooled release, 1180/182/580: every task type with ≥ 50 instances within 2 pp of its target (both as a
    share of each split and as the share of its instances each split gets), test's mean nearest-neighbour
    token Jaccard with train+dev under 0.6, and no text straddling — all recomputed from the written files."""
    spec = parse_split_spec("1180,182,580")
    out = tmp_path / "split"
    split_corpus(release_corpus, out, SplitOptions(spec=spec, seed=0, ceilings={"test": 0.6}))
    written = read_instructions(out)
    assert len(written) == 1942
    size = Counter(i.split for i in written)
    assert size == {"train": 1180, "dev": 182, "test": 580}
    types = Counter(t for i in written for t in {t.type for t in i.tasks})
    per_split = {s: Counter(t for i in written if i.split == s for t in {t.type for t in i.tasks}) for s in size}
    for t, n in types.items():
        if n < 50:
            continue
        for s, ns in size.items():
            of_split = abs(per_split[s][t] / ns - n / 1942)
            of_type = abs(per_split[s][t] / n - ns / 1942)
            assert of_split < 0.02 and of_type < 0.02, (t, s, of_split, of_type)
    for arity in (lambda i: len(i.tasks) == 1, lambda i: len(i.tasks) > 1):
        overall = sum(map(arity, written)) / 1942
        for s, ns in size.items():
            assert abs(sum(arity(i) for i in written if i.split == s) / ns - overall) < 0.02

    def words(i):
        return set(normalised_words(i.tokens))

    test = [words(i) for i in written if i.split == "test"]
    rest = [words(i) for i in written if i.split != "test"]
    nn = sum(max(len(a & b) / len(a | b) for b in rest) if a else 0.0 for a in test) / len(test)
    assert nn < 0.6
    report = json.loads((out / "split-report.json").read_text())
    assert report["overlap"]["ceilings"][0]["met"]
    assert next(o for o in report["overlap"]["splits"] if o["split"] == "test")["nn_jaccard"] == pytest.approx(nn, abs=1e-6)
    texts = defaultdict(set)
    for i in written:
        texts[" ".join(normalised_words(i.tokens))].add(i.split)
    assert all(len(v) == 1 for v in texts.values())


def test_a_new_instruction_bridging_two_kept_splits_moves_nothing_and_is_reported():
    a = make(0, ["go", "left"], ["Motion"], trial=1)
    b = make(1, ["turn", "right"], ["Rotation"], trial=2)
    bridge = make(2, ["go", "left"], ["Motion"], trial=2)  # same text as a, same trial as b
    others = [make(3 + i, [f"w{i}", "x"], ["Picking"]) for i in range(20)]
    kept = {a.id: 0, b.id: 2}
    _, r = assign([a, b, bridge, *others], "0.6,0.1,0.3", 0, kept=kept)
    assert r.assignment[0] == 0 and r.assignment[1] == 2
    assert r.assignment[2] == 0  # joins the split holding most of its unit's kept instructions (tie: first)
    assert r.report["leakage"]["straddling_kept_units"] == 1


@pytest.mark.parametrize("families", [("tasks", "arity", "arguments", "corpus"), ("corpus",)])
def test_optional_label_families(families):
    from tage_data.model import Argument

    rng = random.Random(0)
    instructions = []
    for i in range(200):
        args = (Argument(span=Span(start=1, end=1), type=rng.choice(["Theme", "Goal"])),)
        task = Task(span=Span(start=0, end=0), type=rng.choice(TYPES), arguments=args)
        instructions.append(Instruction(id=f"x/{i}", text=f"go w{i}", tokens=("go", f"w{i}"), tasks=(task,),
                                        provenance=Provenance(corpus=rng.choice(["alfred", "huric"]))))
    b = FeatureBuilder(families)
    for ins in instructions:
        b.add(ins)
    f = b.build()
    s = parse_split_spec("0.5,0.5")
    r = split_features(f, s.names, s.counts_for(200), seed=1).report
    labels = {e["label"] for e in r["labels"]}
    assert {"corpus:alfred", "corpus:huric"} <= labels
    assert ("arg:Theme" in labels) == ("arguments" in families)
    assert ("task:Motion" in labels) == ("tasks" in families)
    assert r["largest_deviation"]["all_labels"]["of_split"]["deviation_pp"] < 2.0


def test_cli_warns_when_a_chain_of_groups_makes_sizes_impossible(tmp_path, tage):
    # every instruction shares a text with the next one's trial: a single chain, one unit of 40
    chain = [make(i, ["go", "to", f"room{i // 2}"], ["Motion"], trial=(i + 1) // 2) for i in range(40)]
    rest = [make(100 + i, [f"w{i}"], ["Picking"]) for i in range(10)]
    write_corpus(tmp_path / "c", chain + rest, name="chain")
    code, out, err = tage("split", tmp_path / "c", "--ratios", "0.5,0.5", "-o",
                              tmp_path / "o", "--json")
    assert code == 0
    report = json.loads(out)
    assert report["leakage"]["largest_unit"] == 40
    assert "sizes missed" in err and "--text-min-words" in err
    code, out, err = tage("split", tmp_path / "c", "--ratios", "0.5,0.5", "-o",
                              tmp_path / "o2", "--json", "--no-text-groups")
    report = json.loads(out)
    assert report["leakage"]["largest_unit"] == 2 and [s["instructions"] for s in report["splits"]] == [25, 25]
    assert report["leakage"]["identical_texts_in_several_splits"] == \
        sum(1 for k in range(20) if len({s.split for s in read_instructions(tmp_path / "o2")
                                         if s.text == f"go to room{k}"}) > 1)


def test_output_does_not_depend_on_python_hash_seed(small_corpus, tmp_path):
    """Byte-identical output across processes with different string hashing (no set or hash order leaks in)."""
    import os
    import subprocess

    path, _ = small_corpus
    trees = []
    for hash_seed in ("1", "2"):
        out = tmp_path / f"h{hash_seed}"
        env = {**os.environ, "PYTHONHASHSEED": hash_seed, "PYTHONPATH": str(REPO)}
        subprocess.run([sys.executable, "-m", "tage_data.cli", "split", str(path), "-o", str(out), "--seed", "4",
                        "--stratify", "tasks,arity,corpus", "--max-overlap", "test=0.5"],
                       env=env, check=False, capture_output=True, timeout=120)
        assert (out / "manifest.json").exists()
        trees.append(tree_bytes(out))
    assert trees[0] == trees[1]
