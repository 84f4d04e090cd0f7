"""The real tagE release (../shared): findings verified by hand, import, stats vs the paper, export."""

import csv
import json
from collections import Counter

import pytest

from tage_data.codecs.seq2seq import parse_seq2seq
from tage_data.codecs.spanstring import scan_span_string
from tage_data.checks import canonicalize_types
from tage_data.corpus import read_instructions, read_manifest
from tage_data.inventory import load_inventory
from tage_data.validator import ValidationOptions, validate_paths

pytestmark = pytest.mark.shared

# (file, physical line, code): each one read in the CSV by hand.
VERIFIED = {
    ("train.csv", 24, "TG101"),   # '3 3 Goal - 6 6 PoseModifier': space after the dash
    ("train.csv", 1014, "TG107"),  # '3 3 Picking 2 2 Theme': missing ';'
    ("train.csv", 1014, "TG505"),  # ... and its seq2seq column has 'picking : pick' with no argument
    ("train.csv", 1158, "TG103"),  # '10 11 Theme -- 10 10 isColor': doubled dash
    ("train.csv", 1158, "TG204"),  # ... and isColor for isColour
    ("train.csv", 985, "TG302"),   # the second 'pick up' substructure repeats the first exactly
    ("dev.csv", 18, "TG202"),      # 'Has_a' for has_a
    ("test.csv", 362, "TG202"),    # 'poseModifier' for PoseModifier
    ("train.csv", 5, "TG602"),     # a double space between two words of the input
    ("test.csv", 167, "TG803"),    # the same input is dev.csv line 101
    ("test.csv", 167, "TG802"),    # ... annotated differently there
    ("train.csv", 902, "TG301"),   # a lone 'Turn' with no argument
}


@pytest.fixture(scope="module")
def findings(release_dir):
    return [f for f in validate_paths([release_dir])]


def test_verified_findings_are_reported(findings):
    got = {(f.file.rsplit("/", 1)[-1], f.line, f.code) for f in findings}
    assert VERIFIED <= got, VERIFIED - got


def test_error_counts_on_the_release(findings):
    errors = [f for f in findings if f.severity == "error"]
    by_code = {}
    for f in errors:
        by_code[f.code] = by_code.get(f.code, 0) + 1
    # 17 errors as measured when writing this test; a change here means the validator's judgement changed
    assert by_code == {"TG103": 1, "TG107": 1, "TG202": 5, "TG204": 1, "TG302": 1, "TG505": 1, "TG802": 6, "TG803": 1}


def test_import_keeps_every_row_with_provenance(imported_release):
    items = read_instructions(imported_release)
    assert len(items) == 1942
    assert {i.split for i in items} == {"train", "dev", "test"}
    assert all(i.provenance.corpus == "tage-release" and i.provenance.row for i in items)
    review = sorted(i.id for i in items if i.status.value == "needs_review")
    assert review == ["tage-release/train/0984", "tage-release/train/1013"]
    assert read_manifest(imported_release).license == "MIT"


def test_imported_corpus_has_only_the_unrepairable_errors(imported_release):
    errors = {(f.code) for f in validate_paths([imported_release]) if f.severity == "error"}
    assert errors == {"TG302", "TG802", "TG803"}


def test_repair_log_names_rows_and_repairs(imported_release):
    log = [json.loads(x) for x in (imported_release / "repairs.jsonl").read_text().splitlines()]
    assert {"id", "file", "line", "code", "action"} <= log[0].keys()
    repaired = {(e["file"], e["line"], e["code"]) for e in log if e["action"] == "repaired"}
    assert ("train.csv", 1158, "TG103") in repaired and ("dev.csv", 18, "TG202") in repaired
    assert ("train.csv", 985, "TG302") in {(e["file"], e["line"], e["code"]) for e in log if e["action"] == "needs_review"}


def test_stats_reproduce_the_paper(imported_release, tage):
    r = tage("stats", imported_release, "--json")
    data = json.loads(r.out)
    assert data["reference_comparison"]["figures_checked"] == 60
    assert data["reference_comparison"]["differences"] == []
    assert [data["splits"][s]["instructions"] for s in ("train", "dev", "test")] == [1180, 182, 580]
    assert [data["splits"][s]["single_task"] for s in ("train", "dev", "test")] == [755, 145, 417]


def test_export_reproduces_every_rows_meaning(release_dir, imported_release, tmp_path, tage):
    assert tage("export", "tage-release", imported_release, "-o", tmp_path).code == 0
    inv = load_inventory()
    compared, differing = 0, []
    for split in ("train", "dev", "test"):
        with open(release_dir / "data" / f"{split}.csv", newline="", encoding="utf-8") as f:
            original = list(csv.DictReader(f))
        with open(tmp_path / f"{split}.csv", newline="", encoding="utf-8") as f:
            exported = list(csv.DictReader(f))
        assert len(original) == len(exported)
        for line, (a, b) in enumerate(zip(original, exported), 2):
            assert a["input"].split() == b["input"].split()
            ta = scan_span_string(a["tage_output"], inv.argument_set).tasks()
            tb = scan_span_string(b["tage_output"]).tasks()
            assert canonicalize_types(ta, inv) == tb
            compared += 1
            if parse_seq2seq(a["seq2seq_output"]) != parse_seq2seq(b["seq2seq_output"]):
                differing.append((split, line))
    assert compared == 1942
    # the one row whose columns disagree (train line 1014): the span column wins, so seq2seq gains the argument
    assert differing == [("train", 1014)]


def test_grounding_name_checks_on_the_release(release_dir, imported_release):
    """TG407-TG409 on the release, verified by hand: train.csv line 27 grounds `closet` on a word one letter from
    it (its CD is left ungrounded), lines 1134-1142 ground five blocks as `person`, line 1017 a modifier beside
    its noun. The canonical import gives the same findings as the CSVs."""
    options = ValidationOptions(grounding_names=True, select=frozenset({"TG407", "TG408", "TG409"}))
    found = list(validate_paths([release_dir], options))
    got = {(f.file.rsplit("/", 1)[-1], f.line, f.code) for f in found}
    assert {("train.csv", 27, "TG408"), ("train.csv", 1134, "TG407"), ("train.csv", 1142, "TG407"),
            ("train.csv", 1017, "TG409")} <= got
    assert Counter(f.code for f in found) == {"TG407": 13, "TG408": 3, "TG409": 38}
    canonical = list(validate_paths([imported_release], options))
    assert sorted((f.id, f.code, f.text) for f in canonical) == sorted((f.id, f.code, f.text) for f in found)


def test_the_bundled_errata_fit_the_release_and_touch_train_only(release_dir, imported_release, tmp_path):
    from tage_data.converters.release import import_release
    from tage_data.errata import bundled_errata, load_errata

    out = tmp_path / "corrected"
    report = import_release(release_dir, out, errata=bundled_errata("tage-release"))
    assert report.corrected == len(load_errata(bundled_errata("tage-release")).entries) == 8
    for split in ("dev", "test"):
        assert (out / f"{split}.jsonl").read_bytes() == (imported_release / f"{split}.jsonl").read_bytes()
    plain = {i.id: i for i in read_instructions(imported_release / "train.jsonl")}
    fixed = {i.id: i for i in read_instructions(out / "train.jsonl")}
    changed = sorted(k for k in plain if plain[k] != fixed[k])
    assert changed == sorted(e.id for e in load_errata(bundled_errata("tage-release")).entries)
    options = ValidationOptions(grounding_names=True, select=frozenset({"TG407", "TG408"}))
    left = Counter((f.code, f.id.split("/")[1]) for f in validate_paths([out], options))
    assert left == {("TG407", "train"): 4, ("TG407", "dev"): 1, ("TG407", "test"): 2, ("TG408", "test"): 1}
