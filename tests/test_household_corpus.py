"""The bundled household corpus: coverage, annotation conventions, and agreement of source and build.

Every figure is computed from the files in corpora/household; nothing is taken on trust from its README.
"""

from __future__ import annotations

import csv
import importlib.util
from collections import Counter
from pathlib import Path

import pytest

from tage_data.corpus import read_instructions, read_manifest
from tage_data.grounding import bio_problems, grounding_of
from tage_data.inventory import DEFAULT_VOCABULARY, load_inventory, load_vocabulary
from tage_data.model import Instruction
from tage_data.exports.release import instruction_to_row
from tage_data.validator import ValidationSummary, validate_paths

ROOT = Path(__file__).resolve().parents[1]
HOUSEHOLD = ROOT / "corpora" / "household"
CORPUS = HOUSEHOLD / "corpus"
SOURCE = HOUSEHOLD / "source"
SHARED = ROOT / ".." / "shared"
SPLITS = ("train", "dev", "test")

# Anaphoric pronouns: never annotated themselves, the argument points at the antecedent instead.
ANAPHORA = {"it", "them", "they", "its", "their"}
# Words an argument span must not start with (spans are noun phrases without determiners).
# Left out of an argument span; a possessive or "some" stays in it, as in the release (inside 70:1 for "my",
# 52:2 for "your", 6:1 for "some" over its three splits)
DETERMINERS = {"the", "a", "an", "this", "that", "these", "those", "all", "both", "each", "every", "any"}
KEPT_DETERMINERS = {"my", "your", "his", "her", "our", "their", "some"}
ATTRIBUTE_MODIFIERS = {"isColour", "isSize", "isShape", "isMaterial", "isCount", "isMultiple"}
SPATIAL_MODIFIERS = {"Relation", "PoseModifier"}
NOT_OBJECTS = {"Manner", "Degree", "Operational_state", "Desired_state", "Agent"}


def _load_build():
    spec = importlib.util.spec_from_file_location("household_build", HOUSEHOLD / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def corpus() -> list[Instruction]:
    return read_instructions(CORPUS)


@pytest.fixture(scope="module")
def inventory():
    return load_inventory()


def _norm(text: str) -> str:
    return " ".join(text.lower().split())


def _source_rows() -> dict[str, list[dict[str, str]]]:
    out = {}
    for split in SPLITS:
        with open(SOURCE / f"{split}.csv", newline="", encoding="utf-8") as f:
            out[split] = list(csv.DictReader(f))
    return out


# --- size, splits, leakage -------------------------------------------------------------------------------

def test_size_and_split_proportions(corpus):
    assert len(corpus) >= 180
    per_split = Counter(ins.split for ins in corpus)
    assert set(per_split) == set(SPLITS)
    for split, share in (("train", 0.60), ("dev", 0.10), ("test", 0.30)):
        assert abs(per_split[split] / len(corpus) - share) < 0.05, (split, per_split)


def test_no_input_in_two_splits_and_no_duplicates(corpus):
    seen: dict[str, str] = {}
    for ins in corpus:
        key = _norm(ins.text)
        assert key not in seen, f"{ins.id} repeats an input of split {seen[key]}: {ins.text!r}"
        seen[key] = ins.split


def test_ids_follow_the_household_scheme(corpus):
    for split in SPLITS:
        ids = [ins.id for ins in corpus if ins.split == split]
        assert ids == [f"household/{split}/{i:04d}" for i in range(1, len(ids) + 1)]
    assert {ins.provenance.corpus for ins in corpus} == {"household"}
    assert {ins.status.value for ins in corpus} == {"done"}


# --- coverage of the inventories -------------------------------------------------------------------------

def test_every_task_type_at_least_five_times_and_in_every_split(corpus, inventory):
    total = Counter(t.type for ins in corpus for t in ins.tasks)
    assert set(total) == set(inventory.task_set)
    assert min(total.values()) >= 5, total
    for split in SPLITS:
        present = {t.type for ins in corpus if ins.split == split for t in ins.tasks}
        assert present == set(inventory.task_set), (split, set(inventory.task_set) - present)


def test_every_argument_type_at_least_five_times(corpus, inventory):
    total = Counter(a.type for ins in corpus for t in ins.tasks for a in t.arguments)
    assert set(total) == set(inventory.argument_set)
    assert min(total.values()) >= 5, total


def test_every_modifier_type_at_least_five_times(corpus, inventory):
    total = Counter(m.type for ins in corpus for t in ins.tasks for a in t.arguments for m in a.modifiers)
    assert set(total) == set(inventory.modifier_set)
    assert min(total.values()) >= 5, total


def test_at_least_forty_percent_multi_task(corpus):
    multi = sum(ins.is_multi_task for ins in corpus)
    assert multi / len(corpus) >= 0.40, f"{multi} of {len(corpus)}"
    assert max(len(ins.tasks) for ins in corpus) >= 4


# --- the phenomena the tagE scheme exists for -----------------------------------------------------------

def _shared_spans(ins: Instruction) -> dict[tuple[int, int], set[tuple[int, str]]]:
    """argument span -> {(task index, argument type)} for spans used by two or more tasks."""
    uses: dict[tuple[int, int], set[tuple[int, str]]] = {}
    for ti, t in enumerate(ins.tasks):
        for a in t.arguments:
            uses.setdefault((a.span.start, a.span.end), set()).add((ti, a.type))
    return {s: u for s, u in uses.items() if len({ti for ti, _ in u}) > 1}


def _retyped(uses: set[tuple[int, str]]) -> bool:
    """Whether the tasks sharing a span give it different types (e.g. Goal of Motion, Container_portal of
    Opening), as opposed to the same types in every task."""
    per_task: dict[int, set[str]] = {}
    for ti, typ in uses:
        per_task.setdefault(ti, set()).add(typ)
    return len({frozenset(types) for types in per_task.values()}) > 1


def test_shared_arguments_same_and_different_type(corpus):
    shared = [ins for ins in corpus if _shared_spans(ins)]
    retyped = [ins for ins in corpus if any(_retyped(uses) for uses in _shared_spans(ins).values())]
    assert len(shared) >= 40, len(shared)
    assert len(retyped) >= 8, [i.text for i in retyped]


def test_pronouns_point_at_their_antecedent(corpus):
    """An anaphoric pronoun is never an argument; the task after it takes the earlier antecedent span."""
    resolved = 0
    for ins in corpus:
        low = [t.lower() for t in ins.tokens]
        for t in ins.tasks:
            for a in t.arguments:
                words = set(low[a.span.start : a.span.end + 1])
                assert not words <= ANAPHORA, f"{ins.id}: argument {a.type} is the pronoun {ins.phrase(a.span)!r}"
        pronouns = [i for i, w in enumerate(low) if w in ANAPHORA]
        for p in pronouns:
            # the task whose span is closest before the pronoun governs it
            governing = max((t for t in ins.tasks if t.span.end < p), key=lambda t: t.span.end, default=None)
            if governing and any(a.span.end < governing.span.start for a in governing.arguments):
                resolved += 1
                break
    assert resolved >= 40, resolved


def test_two_types_on_one_span_within_a_task(corpus):
    double = Counter()
    for ins in corpus:
        for t in ins.tasks:
            by_span: dict[tuple[int, int], set[str]] = {}
            for a in t.arguments:
                by_span.setdefault((a.span.start, a.span.end), set()).add(a.type)
            for types in by_span.values():
                if len(types) > 1:
                    double[tuple(sorted(types))] += 1
    assert sum(double.values()) >= 40, double
    # the two conventions: rooms are Goal/Source and Area, enclosures are Goal/Source and Containing_object
    assert double[("Area", "Goal")] >= 10 and double[("Containing_object", "Goal")] >= 5, double


# --- annotation conventions -----------------------------------------------------------------------------

def test_argument_spans_carry_no_determiner(corpus):
    kept = 0
    for ins in corpus:
        for t in ins.tasks:
            for a in t.arguments:
                first = ins.tokens[a.span.start].lower()
                assert first not in DETERMINERS, f"{ins.id}: {a.type} {ins.phrase(a.span)!r} starts with {first!r}"
                before = ins.tokens[a.span.start - 1].lower() if a.span.start else ""
                assert before not in KEPT_DETERMINERS, f"{ins.id}: {a.type} {ins.phrase(a.span)!r} leaves out {before!r}"
                kept += first in KEPT_DETERMINERS
    assert kept >= 15  # "my desk", "your charging station", "some water", ...


def test_task_spans_are_the_verb_alone_where_the_release_has_it_so(corpus):
    """"take out", "look for", "make sure", "take a look": the release annotates the verb alone (6, 16, 2 and 1
    times, never the longer phrase); "pick up" keeps its particle (220 times)."""
    spans = Counter(ins.phrase(t.span).lower() for ins in corpus for t in ins.tasks)
    assert not {"take out", "look for", "make sure", "take a look"} & set(spans)
    assert spans["pick up"] >= 5


def test_modifier_positions(corpus):
    """Attributes lie inside their argument; spatial words (top, left, front ...) and has_a lie outside it."""
    for ins in corpus:
        for t in ins.tasks:
            for a in t.arguments:
                for m in a.modifiers:
                    inside = a.span.start <= m.span.start and m.span.end <= a.span.end
                    where = f"{ins.id}: {m.type} {ins.phrase(m.span)!r} of {a.type} {ins.phrase(a.span)!r}"
                    if m.type in ATTRIBUTE_MODIFIERS:
                        assert inside, where
                    elif m.type in SPATIAL_MODIFIERS:
                        assert m.span.end < a.span.start, where
                    else:  # has_a: the part or possession named after the entity
                        assert m.span.start > a.span.end, where


# plural in form only, or a place: no isMultiple expected
NOT_PLURAL = {"glass", "glasses", "scissors", "stairs"}


def test_plural_objects_are_marked(corpus):
    """A plural object gets isMultiple, or isCount when a number is given (never both)."""
    for ins in corpus:
        for t in ins.tasks:
            for a in t.arguments:
                kinds = {m.type for m in a.modifiers} & {"isMultiple", "isCount"}
                assert len(kinds) < 2, f"{ins.id}: {ins.phrase(a.span)!r} has isMultiple and isCount"
                head = ins.tokens[a.span.end].lower()
                if a.type not in NOT_OBJECTS and head.endswith("s") and head not in NOT_PLURAL:
                    assert kinds, f"{ins.id}: plural {a.type} {ins.phrase(a.span)!r} lacks isMultiple/isCount"


def test_has_a_points_at_a_category_in_being_in_category(corpus):
    for ins in corpus:
        for t in ins.tasks:
            if t.type != "Being_in_category":
                continue
            categories = {a.span for a in t.arguments if a.type == "Category"}
            for a in t.arguments:
                for m in a.modifiers:
                    if m.type == "has_a":
                        assert m.span in categories, f"{ins.id}: has_a {ins.phrase(m.span)!r} is not a Category"


def test_a_shared_argument_keeps_its_modifiers(corpus):
    """The same span with the same type carries the same modifiers in every task."""
    for ins in corpus:
        seen: dict[tuple, tuple] = {}
        for t in ins.tasks:
            for a in t.arguments:
                key = (a.span, a.type)
                assert seen.setdefault(key, a.modifiers) == a.modifiers, f"{ins.id}: {ins.phrase(a.span)!r}"


# --- grounding layer ------------------------------------------------------------------------------------

def test_grounding_layer_against_tage_release(corpus):
    vocab = load_vocabulary(DEFAULT_VOCABULARY)
    labels = Counter()
    for ins in corpus:
        layer = ins.layer(DEFAULT_VOCABULARY)
        assert layer is not None and len(layer.tags) == len(ins.tokens), ins.id
        assert not bio_problems(layer.tags, vocab.class_names), ins.id
        for t in ins.tasks:
            for a in t.arguments:
                label = grounding_of(layer, a.span)
                labels[label] += 1
                if a.type in NOT_OBJECTS:
                    assert label == "unk", f"{ins.id}: {a.type} {ins.phrase(a.span)!r} grounded as {label}"
                if a.type in ("Recipient", "Cotheme") and ins.phrase(a.span).lower() == "me":
                    assert label == "person", ins.id
    grounded = sum(n for label, n in labels.items() if label != "unk")
    assert grounded / sum(labels.values()) > 0.5, labels
    assert len(set(labels) - {"unk"}) >= 40, sorted(labels)


# --- validator, source and build agree ------------------------------------------------------------------

@pytest.mark.parametrize("path", [CORPUS, SOURCE], ids=["corpus", "source"])
def test_validator_reports_no_errors_and_only_deliberate_warnings(path):
    # validated one at a time: together, the cross-file checks would rightly flag every input twice
    summary = ValidationSummary()
    findings = list(validate_paths([path], summary=summary))
    assert summary.errors == 0, [f.message for f in findings if f.severity == "error"]
    assert {f.code for f in findings} <= {"TG304"}, sorted({f.code for f in findings})
    assert summary.instructions == len(read_instructions(CORPUS))


def test_source_rows_are_the_canonical_export_of_the_corpus(corpus):
    rows = _source_rows()
    for split in SPLITS:
        built = [ins for ins in corpus if ins.split == split]
        assert len(built) == len(rows[split])
        for ins, row in zip(built, rows[split]):
            assert instruction_to_row(ins) == (row["input"], row["tage_output"], row["seq2seq_output"]), ins.id


def test_rebuilding_reproduces_the_committed_corpus(tmp_path):
    build = _load_build()
    out = tmp_path / "household"
    manifest = build.build(out)
    assert manifest.name == "household" and manifest.license == "MIT"
    committed = read_manifest(CORPUS)
    assert [(f.path, f.sha256, f.instructions) for f in manifest.files] == \
           [(f.path, f.sha256, f.instructions) for f in committed.files]
    for f in committed.files:
        assert (out / f.path).read_bytes() == (CORPUS / f.path).read_bytes()


def test_build_refuses_a_broken_source(tmp_path):
    from tage_data.errors import InputError

    build = _load_build()
    src = tmp_path / "source"
    src.mkdir()
    for split in SPLITS:
        (src / f"{split}.csv").write_bytes((SOURCE / f"{split}.csv").read_bytes())
    lines = (src / "dev.csv").read_text(encoding="utf-8").splitlines(keepends=True)
    # an argument type that does not exist, on the first data row
    lines[1] = lines[1].replace("Goal", "Gaol", 1)
    (src / "dev.csv").write_text("".join(lines), encoding="utf-8")
    with pytest.raises(InputError) as err:
        build.build(tmp_path / "out", src)
    assert "dev.csv:2" in str(err.value) and not (tmp_path / "out").exists()


# --- not taken from a public corpus ---------------------------------------------------------------------

@pytest.mark.shared
def test_no_sentence_of_the_tage_release(corpus):
    data = SHARED / "corpora" / "tage-release" / "data"
    if not data.is_dir():
        pytest.skip("../shared/corpora/tage-release is absent")
    release = set()
    for path in sorted(data.glob("*.csv")):
        with open(path, newline="", encoding="utf-8") as f:
            release.update(_norm(r["input"]) for r in csv.DictReader(f))
    assert len(release) > 1000
    clashes = [ins.text for ins in corpus if _norm(ins.text) in release]
    assert not clashes, clashes


def _strip(text: str) -> str:
    return _norm(text).rstrip(". ")


@pytest.mark.shared
def test_no_sentence_of_alfred_or_huric(corpus):
    import json
    import re

    alfred = SHARED / "corpora" / "alfred" / "annotations.jsonl"
    huric = SHARED / "corpora" / "huric"
    if not alfred.is_file() or not huric.is_dir():
        pytest.skip("../shared/corpora/alfred or ../shared/corpora/huric is absent")
    public: set[str] = set()
    with open(alfred, encoding="utf-8") as f:
        for line in f:
            for ann in json.loads(line)["anns"]:
                public.update(_strip(s) for s in [*ann["high_descs"], ann["task_desc"]])
    for path in huric.rglob("*.hrc"):
        text = path.read_text(encoding="utf-8", errors="replace")
        public.update(_strip(m) for m in re.findall(r"<sentence>(.*?)</sentence>", text, re.S))
    assert len(public) > 100_000
    clashes = [ins.text for ins in corpus if _strip(ins.text) in public]
    assert not clashes, clashes


def test_a_vocative_robot_is_not_an_agent(corpus):
    """The release never makes "robot" an Agent (0 of its 60); "you" of "can you" is one (201 of 218)."""
    phrases = Counter(ins.phrase(a.span).lower() for ins in corpus for t in ins.tasks for a in t.arguments
                      if a.type == "Agent")
    assert "robot" not in phrases and phrases["you"] >= 10
    assert any(tok.lower() == "robot" for ins in corpus for tok in ins.tokens)  # the vocative still occurs
