"""HuRIC 2.1 -> tagE: hand-written fixtures (tests/fixtures/huric) and the real corpus in ../shared when present."""

from __future__ import annotations

import json
import os
from collections import Counter
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tage_data.converters.huric import HuricOptions, HuricReport, import_huric, iter_huric
from tage_data.converters.huric_mapping import ElementRule, HuricMapping, load_mapping
from tage_data.converters.huric_spans import Sentence, find_head, nested_arguments, partitive_span, tage_span, whole_span
from tage_data.converters.huric_readme import parse_readme_tables
from tage_data.converters.huric_xml import FrameElement, HuricFileError, Token, parse_xml, read_hrc
from tage_data.corpus import read_instructions
from tage_data.errors import InputError
from tage_data.grounding import grounding_of
from tage_data.validator import ValidationSummary, validate_paths

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "huric"
REAL = Path(__file__).resolve().parents[1] / ".." / "shared" / "corpora" / "huric"


ROOT = Path(__file__).resolve().parents[1]


def cli(*args: str) -> subprocess.CompletedProcess:
    """Run ``tage`` as a user does (errors are turned into messages in ``tage_data.cli.main``)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"}
    return subprocess.run([sys.executable, "-m", "tage_data.cli", *args], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=120)


def convert(folder: Path = FIXTURES, **options) -> tuple[dict, HuricReport]:
    report = HuricReport()
    return {i.id: i for i in iter_huric(folder, HuricOptions(**options), report)}, report


def describe(ins) -> list[tuple]:
    """Each task as (type, phrase, [(argument type, phrase, [(modifier type, phrase)])])."""
    return [(t.type, ins.phrase(t.span),
             [(a.type, ins.phrase(a.span), [(m.type, ins.phrase(m.span)) for m in a.modifiers]) for a in t.arguments])
            for t in ins.tasks]


def errors_of(path: Path) -> list:
    summary = ValidationSummary()
    return [f for f in validate_paths([path], None, summary) if f.severity == "error"]


# --------------------------------------------------------------------------------------------- reading

def test_both_frame_element_shapes_read_the_same():
    a, b = read_hrc(FIXTURES / "en/Mini/101.hrc"), read_hrc(FIXTURES / "en/Mini/102.hrc")
    assert [(e.name, e.token_ids, e.head) for e in a.frames[0].elements] == \
        [(e.name, e.token_ids, e.head) for e in b.frames[0].elements]
    assert [e.token_ids for e in b.frames[0].elements] == [(3, 4, 5), tuple(range(6, 13))]
    assert [e.head for e in b.frames[0].elements] == [5, 12]
    got, _ = convert()
    assert describe(got["huric/en/Mini/101"]) == describe(got["huric/en/Mini/102"])


def test_element_without_semantic_head_is_read():
    ex = read_hrc(FIXTURES / "en/Mini/103.hrc")
    assert ex.frames[0].elements[0].head is None
    assert ex.frames[0].elements[1].head == 6


@pytest.mark.parametrize("doc, what", [
    (b'<?xml version="1.0"?>\n<!DOCTYPE huricExample [\n<!ELEMENT huricExample ANY>\n]>\n<huricExample/>', "DTD"),
    (b'<?xml version="1.0"?>\n<!DOCTYPE x [\n<!ENTITY lol "lol">\n]>\n<huricExample>&lol;</huricExample>', "DTD"),
    (b'<?xml version="1.0"?>\n<!DOCTYPE x SYSTEM "http://example.org/x.dtd">\n<huricExample/>', "DTD"),
])
def test_dtd_entities_and_external_references_are_refused(doc, what):
    with pytest.raises(HuricFileError) as e:
        parse_xml(doc, "bad.hrc")
    assert "refused" in e.value.message and what in e.value.message
    assert e.value.file == "bad.hrc" and e.value.line == 2


def test_entity_declaration_refused_even_when_dtds_would_pass():
    from defusedxml import EntitiesForbidden
    from defusedxml.ElementTree import DefusedXMLParser

    # the same protection one level down: defusedxml's entity guard, which our parser also enables
    parser = DefusedXMLParser(forbid_dtd=False, forbid_entities=True, forbid_external=True)
    with pytest.raises(EntitiesForbidden):
        parser.feed(b'<!DOCTYPE x [<!ENTITY a "b">]><x>&a;</x>')


def test_truncated_file_reports_name_and_line():
    data = (FIXTURES / "en/Mini/101.hrc").read_bytes()[:900]
    with pytest.raises(HuricFileError) as e:
        parse_xml(data, "en/Mini/cut.hrc")
    assert e.value.file == "en/Mini/cut.hrc"
    assert e.value.line == data.count(b"\n") + 1 or e.value.line == data.count(b"\n")
    assert "truncated" in e.value.message


def test_structural_problem_reports_the_line_of_the_element(tmp_path):
    text = (FIXTURES / "en/Mini/101.hrc").read_text().replace('<token id="12"/>\n              </frameElement>',
                                                             '<token id="42"/>\n              </frameElement>')
    (tmp_path / "x.hrc").write_text(text)
    with pytest.raises(HuricFileError) as e:
        read_hrc(tmp_path / "x.hrc")
    line = text.splitlines().index('                <token id="42"/>') + 1
    assert e.value.line == line and "token 42" in e.value.message


def test_broken_files_are_reported_and_the_rest_converts(tmp_path):
    corpus = tmp_path / "huric"
    shutil.copytree(FIXTURES, corpus)
    (corpus / "en/Mini/900.hrc").write_bytes((FIXTURES / "en/Mini/101.hrc").read_bytes()[:700])
    (corpus / "en/Mini/901.hrc").write_text('<?xml version="1.0"?>\n<!DOCTYPE a [<!ENTITY e SYSTEM "file:///etc/passwd">]>\n<a>&e;</a>')
    out = tmp_path / "out"
    result = cli("import", "huric", str(corpus), "-o", str(out))
    assert result.returncode == 1, result.stderr
    assert "en/Mini/900.hrc:" in result.stderr and "en/Mini/901.hrc:2" in result.stderr
    assert len(read_instructions(out)) == 6
    report = json.loads((out / "huric-report.json").read_text())
    assert {p["file"] for p in report["problems"]} == {"en/Mini/900.hrc", "en/Mini/901.hrc"}


# --------------------------------------------------------------------------------------------- mapping & spans

def test_tage_spans_trim_to_the_noun_phrase_and_keep_spatial_words_as_modifiers():
    got, _ = convert()
    assert describe(got["huric/en/Mini/101"]) == [
        ("Placing", "put", [("Theme", "red cup", [("isColour", "red")]),
                            ("Goal", "big table", [("isSize", "big"), ("Relation", "left")])])]


def test_huric_spans_keep_whole_constituents():
    got, _ = convert(spans="huric")
    assert describe(got["huric/en/Mini/101"]) == [
        ("Placing", "put", [("Theme", "the red cup", []), ("Goal", "on the left of the big table", [])])]


def test_frames_and_elements_map_through_the_data_file():
    got, report = convert()
    ins = got["huric/en/Mini/103"]
    # Taking -> Picking, Bringing -> Bringing, Beneficiary -> Recipient, Purpose has no slot (dropped);
    # a room as Source is also an Area, as tagE annotates it
    assert describe(ins) == [("Picking", "grab", [("Theme", "book", []), ("Source", "kitchen", []),
                                                  ("Area", "kitchen", [])]),
                             ("Bringing", "bring", [("Theme", "it", []), ("Recipient", "me", [])])]
    assert ins.status.value == "needs_review"
    assert report.elements_unmapped["Purpose"] == 1
    assert report.frames_mapped[("Taking", "Picking")] == 1
    assert report.elements_mapped[("Beneficiary", "Recipient")] == 1


def test_mapping_exceptions_room_and_when_element():
    m = load_mapping()
    from tage_data.converters.huric_xml import Frame

    frame = Frame("Inspecting", (1,), (FrameElement("Ground", (2,), 2, 0), FrameElement("Desired_state", (3,), 3, 0)), 0)
    rule, task = m.rule_for(frame)
    assert task == "Checking_state"
    assert m.element_type(rule, "Ground", {"Ground", "Desired_state"}, is_room=False) == "Theme"
    plain = Frame("Inspecting", (1,), (FrameElement("Ground", (2,), 2, 0),), 0)
    rule, task = m.rule_for(plain)
    assert task == "Inspecting"
    assert m.element_type(rule, "Ground", {"Ground"}, is_room=True) == "Area"
    assert m.element_type(rule, "Ground", {"Ground"}, is_room=False) == "Source"
    assert m.element_type(None, "Path", {"Path", "Goal"}, is_room=False) == "coGoal"
    assert m.element_type(None, "Path", {"Path"}, is_room=False) == "Goal"
    # "check the X" is a state check; "in the bin" a container, "in the kitchen" a room (Goal + Area)
    rule, task = m.rule_for(plain, frozenset({"check"}))
    assert task == "Checking_state" and m.element_type(rule, "Ground", {"Ground"}, is_room=False) == "Theme"
    # "in the bin" is both the Goal and a Containing_object (66 of the release's 68 Placing containers)
    placing, _ = m.rule_for(Frame("Placing", (1,), (), 0))
    assert m.element_type(placing, "Goal", {"Goal"}, is_room=False, inside=True) == "Goal"
    assert m.also_types(placing, "Goal", is_room=False, inside=True) == ("Containing_object",)
    assert m.also_types(placing, "Goal", is_room=False, inside=False) == ()
    assert m.element_type(placing, "Goal", {"Goal"}, is_room=True, inside=True) == "Goal"
    assert m.also_types(None, "Goal", is_room=True) == ("Area",) and m.also_types(placing, "Goal", True) == ()
    # a mapping of one's own may still replace the type instead ('inside')
    own = HuricMapping({}, {"Goal": ElementRule.parse({"type": "Goal", "inside": "Containing_object"}, "test")}, {})
    assert own.element_type(None, "Goal", {"Goal"}, is_room=False, inside=True) == "Containing_object"
    assert own.also_types(None, "Goal", is_room=False, inside=True) == ()
    # "get X" is Bringing in tagE (21 of the release's 24 "get" tasks)
    taking = Frame("Taking", (1,), (), 0)
    assert m.rule_for(taking, frozenset({"get"}))[1] == "Bringing" and m.rule_for(taking)[1] == "Picking"


def test_unmapped_frames_dropped_or_kept():
    got, report = convert()
    assert got["huric/en/Mini/104"].tasks == () and got["huric/en/Mini/104"].status.value == "todo"
    assert report.frames_unmapped["Attaching"] == 1
    kept, report = convert(keep_unmapped=True)
    assert describe(kept["huric/en/Mini/104"]) == [("Attaching", "connect", [("Theme", "cable", []), ("Goal", "wall", [])])]  # elements still map
    assert [a[0] for a in describe(kept["huric/en/Mini/103"])[1][2]] == ["Theme", "Recipient", "Purpose"]
    assert kept["huric/en/Mini/104"].status.value == "needs_review"
    assert "kept under their HuRIC names" in kept["huric/en/Mini/104"].notes[-1]
    assert report.frames_unmapped["Attaching"] == 1


def test_pronoun_resolution_only_when_asked():
    plain, _ = convert()
    resolved, report = convert(resolve_pronouns=True)
    assert describe(plain["huric/en/Mini/103"])[1][2][0] == ("Theme", "it", [])
    assert describe(resolved["huric/en/Mini/103"])[1][2][0] == ("Theme", "book", [])
    assert report.pronouns["resolved through the lexical groundings"] == 1


def test_italian_heads_adjectives_and_multiword_names():
    got, report = convert()
    ins = got["huric/it/201"]
    assert describe(ins) == [("Bringing", "porta", [("Theme", "libro rosso", [("isColour", "rosso")]),
                                                   ("Goal", "camera da letto", []), ("Area", "camera da letto", [])])]
    assert ins.split == "it"
    # a spatial noun before a preposition is not the head, and "nel centro di" is no container
    assert describe(got["huric/it/202"]) == [("Placing", "metti", [("Theme", "tazza", []),
                                                                   ("Goal", "tavola", [("Relation", "centro")])])]
    assert ins.provenance.extra["language"] == "it" and ins.provenance.extra["subset"] is None
    assert ins.grounding == ()  # no lexicalGroundings in the file: no layer rather than an all-O one
    assert report.anomalies["element without semanticHead (head derived)"] >= 3


# --------------------------------------------------------------------------------------------- grounding & provenance

def test_grounding_layer_through_the_type_map():
    got, _ = convert()
    ins = got["huric/en/Mini/101"]
    layer = ins.layer("tage-release@1")
    assert layer.tags[4] == "B-cup" and layer.tags[11] == "B-table" and layer.tags.count("O") == 10
    theme, goal = ins.tasks[0].arguments
    assert grounding_of(layer, theme.span) == "cup" and grounding_of(layer, goal.span) == "table"


def test_grounding_with_the_semantic_map_types_as_vocabulary():
    got, _ = convert(vocabulary="huric-types")
    layer = got["huric/en/Mini/101"].layer("huric-types")
    assert layer.vocabulary == "huric-types@2.1"
    assert [t for t in layer.tags if t != "O"] == ["B-Cup", "B-Table"]


def test_no_grounding_layer_when_asked():
    got, _ = convert(vocabulary=None)
    assert all(i.grounding == () for i in got.values())


def test_provenance_keeps_file_ids_and_the_semantic_map():
    got, _ = convert()
    p = got["huric/en/Mini/101"].provenance
    assert (p.corpus, p.original_id, p.file) == ("huric", "101", "en/Mini/101.hrc")
    assert p.extra["subset"] == "Mini" and p.extra["language"] == "en" and p.extra["version"] == "2.1"
    cup = next(e for e in p.extra["semantic_map"] if e["atom"] == "cup_1")
    assert cup["type"] == "Cup" and cup["lexical_references"] == ["cup", "mug"]
    assert cup["coordinate"] == {"angle": 0.0, "x": 1.0, "y": 2.0, "z": 0.0}
    assert {"token": 4, "atom": "cup_1"} in p.extra["lexical_groundings"]
    assert p.extra["frames"][0]["elements"][1] == {"element": "Goal", "start": 5, "end": 11, "head": 11}


# --------------------------------------------------------------------------------------------- corpus, report, CLI

def test_import_validates_and_compares_with_the_readme(tmp_path):
    out = tmp_path / "out"
    report = import_huric(FIXTURES, out, HuricOptions(resolve_pronouns=True))
    assert errors_of(out) == []
    c = report.comparison
    assert c.readme_found and c.checked > 10
    by_name = {(d.what, d.language, d.name): d for d in c.disagreements}
    # the fixture README says 2 Bringing in English, the data has 1; and 6 predicates for 5
    assert by_name[("frame", "en", "Bringing")].difference == -1
    assert by_name[("predicates", "en", "")].data == 5 and by_name[("predicates", "en", "")].readme == 6
    assert ("examples", "en", "") not in by_name and ("frame", "it", "Bringing") not in by_name
    saved = json.loads((out / "huric-report.json").read_text())
    assert saved["readme_comparison"]["agree"] == c.agree


def test_readme_table_parsing_pairs_columns():
    t = parse_readme_tables((FIXTURES / "README.md").read_text())
    assert t.examples == {"en": 4, "it": 2} and t.predicates == {"en": 6, "it": 2}
    assert t.frames[("en", "Taking")] == 1 and t.frames[("en", "Attaching")] == 1
    assert t.elements[("en", "Bringing", "Beneficiary")] == 1 and t.elements[("en", "Taking", "Source")] == 1
    assert t.elements[("it", "Bringing", "Goal")] == 1


def test_keep_unmapped_output_is_reported_by_the_validator(tmp_path):
    out = tmp_path / "out"
    import_huric(FIXTURES, out, HuricOptions(keep_unmapped=True))
    codes = {f.code for f in errors_of(out)}
    assert codes == {"TG201"}  # Attaching and Purpose are not tagE types: an annotator must map them


def test_cli_bad_input_is_one_clear_error(tmp_path):
    r = cli("import", "huric", str(tmp_path / "nope"), "-o", str(tmp_path / "o"))
    assert r.returncode == 2 and "not a folder" in r.stderr and "Traceback" not in r.stderr
    r = cli("import", "huric", str(FIXTURES), "-o", str(tmp_path / "o"), "--spans", "xml")
    assert r.returncode == 2 and "--spans" in r.stderr
    bad = tmp_path / "m.json"
    bad.write_text('{"frames": {}')
    r = cli("import", "huric", str(FIXTURES), "-o", str(tmp_path / "o"), "--mapping", str(bad))
    assert r.returncode == 2 and "m.json:1" in r.stderr
    assert not (tmp_path / "o").exists()


def test_type_map_must_name_real_classes(tmp_path):
    from tage_data.converters.huric_mapping import load_type_map

    bad = tmp_path / "t.json"
    bad.write_text('{"vocabulary": "tage-release@1", "types": {"Couch": "couch"}}')
    with pytest.raises(InputError) as e:
        load_type_map("tage-release@1", bad)
    assert "'couch'" in e.value.message and "not a class" in e.value.message


def test_output_is_atomic_when_a_mapping_is_broken(tmp_path):
    out = tmp_path / "out"
    import_huric(FIXTURES, out)
    before = (out / "en.jsonl").read_bytes()
    bad = tmp_path / "m.json"
    bad.write_text('{"frames": {"Motion": {"task": "Motion"}}, "elements": {}, "pos": {"en": {}}}')
    with pytest.raises(InputError):
        import_huric(FIXTURES, out, HuricOptions(mapping=bad))
    assert (out / "en.jsonl").read_bytes() == before


def test_a_failure_writing_the_report_leaves_the_output_as_it_was(tmp_path, monkeypatch):
    out = tmp_path / "out"
    import_huric(FIXTURES, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert "huric-report.json" in before

    def disk_full(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(json, "dumps", disk_full)  # the report is the only JSON the importer writes itself
    monkeypatch.setattr(json, "dump", disk_full)
    with pytest.raises(InputError, match="disk full"):  # one message, no traceback
        import_huric(FIXTURES, out, HuricOptions(resolve_pronouns=True))
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    with pytest.raises(InputError, match="disk full"):
        import_huric(FIXTURES, tmp_path / "new")
    assert not (tmp_path / "new").exists()  # not a corpus without its report


def test_cli_vocabulary_option_and_its_short_alias(tage, tmp_path):
    r = tage("import", "huric", FIXTURES, "-o", tmp_path / "own", "--vocabulary", "huric-types")
    assert r.code == 0, r.err
    assert {g.vocabulary.split("@")[0] for i in read_instructions(tmp_path / "own") for g in i.grounding} == {"huric-types"}
    assert tage("import", "huric", FIXTURES, "-o", tmp_path / "none", "--vocab", "none").code == 0
    assert all(not i.grounding for i in read_instructions(tmp_path / "none"))


def test_the_manifest_says_what_the_recipe_says(tmp_path):
    from tage_data.corpus import read_manifest
    from tage_data.recipes import load_recipe

    import_huric(FIXTURES, tmp_path / "out")
    m, recipe = read_manifest(tmp_path / "out"), load_recipe("huric")
    assert (m.name, m.description, m.license, m.citation, m.homepage) == (
        recipe.name, recipe.description, recipe.license, recipe.citation, recipe.homepage)
    assert m.version == "2.1"


# --------------------------------------------------------------------------------------------- the real corpus

real = pytest.mark.skipif(not REAL.is_dir(), reason="HuRIC 2.1 not in ../shared/corpora/huric")


@real
def test_real_corpus_converts_and_validates(tmp_path):
    out = tmp_path / "huric"
    report = import_huric(REAL, out, HuricOptions(resolve_pronouns=True))
    assert report.problems == []
    assert dict(report.examples) == {"en": 656, "it": 241}
    assert errors_of(out) == []
    by_name = {(d.what, d.language, d.name): d for d in report.comparison.disagreements}
    # examples per language agree with the README; frames per type disagree for a few frames (DATA-NOTES)
    assert ("examples", "en", "") not in by_name and ("examples", "it", "") not in by_name
    motion = by_name[("frame", "en", "Motion")]
    assert motion.readme == 143 and motion.data < motion.readme
    assert ("frame", "en", "Bringing") not in by_name


@real
@pytest.mark.parametrize("options", [dict(spans="huric"), dict(vocabulary="huric-types"), dict(languages=("it",))])
def test_real_corpus_variants_validate(tmp_path, options):
    out = tmp_path / "huric"
    report = import_huric(REAL, out, HuricOptions(**options))
    assert report.converted == (241 if options.get("languages") else 897)
    assert errors_of(out) == []
    if options.get("languages"):  # the README's English tables are not compared with an Italian-only conversion
        assert report.comparison.checked > 0
        assert {d.language for d in report.comparison.disagreements} <= {"it"}


def test_language_and_subset_from_any_level_of_the_layout(tmp_path):
    by_subset, _ = convert(FIXTURES / "en" / "Mini")
    assert set(by_subset) == {"huric/en/Mini/101", "huric/en/Mini/102", "huric/en/Mini/103", "huric/en/Mini/104"}
    italian, _ = convert(FIXTURES / "it")
    assert list(italian) == ["huric/it/201", "huric/it/202"]
    loose = tmp_path / "loose"
    loose.mkdir()
    shutil.copy(FIXTURES / "en/Mini/101.hrc", loose / "101.hrc")
    got, report = convert(loose)
    assert list(got) == ["huric/en/101"] and report.anomalies["file outside a language folder (en assumed)"] == 1


def test_nothing_converted_leaves_the_output_alone(tmp_path):
    out = tmp_path / "out"
    import_huric(FIXTURES, out)
    before = sorted(p.name for p in out.iterdir())
    with pytest.raises(InputError) as e:
        import_huric(FIXTURES, out, HuricOptions(languages=("fr",)))
    assert "languages asked for" in e.value.message
    broken = tmp_path / "broken" / "en" / "X"
    broken.mkdir(parents=True)
    (broken / "1.hrc").write_text("<huricExample")
    with pytest.raises(InputError) as e:
        import_huric(tmp_path / "broken", out)
    assert "no file could be converted" in e.value.message and "X/1.hrc" in e.value.fix
    assert sorted(p.name for p in out.iterdir()) == before


def test_semantic_head_outside_its_element_is_rederived(tmp_path):
    folder = tmp_path / "en" / "X"
    folder.mkdir(parents=True)
    text = (FIXTURES / "en/Mini/101.hrc").read_text().replace('type="Theme" semanticHead="5"', 'type="Theme" semanticHead="9"')
    (folder / "1.hrc").write_text(text)
    got, report = convert(tmp_path)
    assert describe(got["huric/en/X/101"])[0][2][0] == ("Theme", "red cup", [("isColour", "red")])
    assert report.anomalies["semanticHead outside its element (head re-derived)"] == 1


# --------------------------------------------------------------------------------------------- span properties

EN_POS = ["DT", "JJ", "NN", "NNS", "IN", "TO", "PRP", "PRP$", "RB", "VB", "CD"]
IT_POS = ["RD", "RI", "S", "A", "E", "EA", "PC", "B", "V", "N"]


@st.composite
def elements(draw):
    lang = draw(st.sampled_from(["en", "it"]))
    pos = draw(st.lists(st.sampled_from(EN_POS if lang == "en" else IT_POS), min_size=1, max_size=10))
    words = draw(st.lists(st.sampled_from(["the", "a", "my", "il", "cup", "red", "w"]), min_size=len(pos),
                          max_size=len(pos)))
    tokens = tuple(Token(i + 1, w, w, p) for i, (w, p) in enumerate(zip(words, pos)))
    start = draw(st.integers(1, len(tokens)))
    end = draw(st.integers(start, len(tokens)))
    head = draw(st.one_of(st.none(), st.integers(1, len(tokens))))
    return lang, tokens, FrameElement("Theme", tuple(range(start, end + 1)), head, 0)


@settings(max_examples=300, deadline=None)
@given(elements())
def test_tage_span_lies_inside_its_element_around_its_head(case):
    lang, tokens, fe = case
    rules = load_mapping().language(lang)
    sent = Sentence(tokens, rules, {t.id: i for i, t in enumerate(tokens)})
    head = find_head(sent, fe, Counter())
    span = tage_span(sent, fe, head, [])
    inside = {i - 1 for i in fe.token_ids}
    assert head in inside and set(range(span.start, span.end + 1)) <= inside
    assert span.start <= head <= span.end
    if span.start < head:
        assert tokens[span.start].surface not in rules.articles  # no leading article before the head


# --------------------------------------------------------------------------------------------- damaged files

FIXTURE_BYTES = [(FIXTURES / p).read_bytes() for p in ("en/Mini/101.hrc", "en/Mini/103.hrc", "it/201.hrc")]


@st.composite
def damaged(draw):
    data = bytearray(draw(st.sampled_from(FIXTURE_BYTES)))
    for _ in range(draw(st.integers(0, 3))):
        i = draw(st.integers(0, len(data) - 1))
        data[i] = draw(st.sampled_from(b'<>"=/ 0123456789x'))
    cut = draw(st.integers(1, len(data)))
    return bytes(data[:cut]) if draw(st.booleans()) else bytes(data)


@settings(max_examples=300, deadline=None)
@given(damaged())
def test_a_damaged_file_is_either_converted_or_reported(data):
    from tage_data.converters.huric_xml import _Reader

    try:
        root, lines = parse_xml(data, "x.hrc")
        ex = _Reader(root, lines, "x.hrc").read()
    except HuricFileError as e:
        assert e.file == "x.hrc" and e.message
        return
    report = HuricReport()
    from tage_data.converters.huric import convert_example
    from tage_data.converters.huric_mapping import load_type_map

    ins = convert_example(ex, Path("en/X/x.hrc"), HuricOptions(resolve_pronouns=True), load_mapping(),
                          load_type_map("tage-release@1"), report)
    assert len(ins.tokens) == len(ex.tokens)


@pytest.mark.parametrize("encoding", [b"U0F-8", b"UTF-7"])  # unknown; multi-byte, which expat refuses
def test_unknown_encoding_is_reported_not_raised(encoding):
    data = (FIXTURES / "en/Mini/101.hrc").read_bytes().replace(b"UTF-8", encoding, 1)
    with pytest.raises(HuricFileError) as e:
        parse_xml(data, "enc.hrc")
    assert e.value.line == 1 and "decode" in e.value.message


@pytest.mark.parametrize("digit", ["٣", "３", "३", "99999999999999999999"])
def test_token_ids_must_be_ascii_whole_numbers(tmp_path, digit):
    """int() reads Arabic-Indic and full-width digits: a HuRIC id must be plain ASCII, and small."""
    text = (FIXTURES / "en/Mini/101.hrc").read_text().replace('<token id="12"/>', f'<token id="{digit}"/>', 1)
    assert digit in text
    (tmp_path / "x.hrc").write_text(text)
    with pytest.raises(HuricFileError) as e:
        read_hrc(tmp_path / "x.hrc")
    assert "ASCII digits" in e.value.message and e.value.line == text.splitlines().index(
        next(ln for ln in text.splitlines() if f'id="{digit}"' in ln)) + 1


# --------------------------------------------------------------------------------------------- tagE's readings inside an element

def write_hrc(folder: Path, ex_id: int, words: str, frames: list[tuple[str, list[int], list[tuple[str, list[int], int]]]]):
    """One command: ``words`` as "word/POS ..."; each frame (name, lexical-unit ids, [(element, ids, head id)])."""
    tokens = [w.rsplit("/", 1) for w in words.split()]
    toks = "\n".join(f'<token id="{i}" lemma="{w}" pos="{p}" surface="{w}"/>' for i, (w, p) in enumerate(tokens, 1))
    frs = "\n".join(
        f'<frame name="{name}"><lexicalUnit>{"".join(f"<token id={chr(34)}{t}{chr(34)}/>" for t in lu)}</lexicalUnit>'
        "<frameElements>" + "".join(
            f'<frameElement type="{el}" semanticHead="{h}">{"".join(f"<token id={chr(34)}{t}{chr(34)}/>" for t in ids)}'
            "</frameElement>" for el, ids, h in elements) + "</frameElements></frame>"
        for name, lu, elements in frames)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{ex_id}.hrc").write_text(
        f'<?xml version="1.0" encoding="UTF-8"?>\n<huricExample id="{ex_id}"><commands><command>'
        f'<sentence>{" ".join(w for w, _ in tokens)}</sentence><tokens>{toks}</tokens>'
        f'<semantics><frames>{frs}</frames></semantics></command></commands></huricExample>')


def test_expletive_there_containers_and_get_follow_the_release(tmp_path):
    folder = tmp_path / "en" / "R"
    write_hrc(folder, 1, "there/EX is/VBZ a/DT cup/NN on/IN the/DT table/NN",
              [("Being_located", [1, 2], [("Theme", [3, 4], 4), ("Location", [5, 6, 7], 7)])])
    write_hrc(folder, 2, "put/VB the/DT spoon/NN in/IN the/DT drawer/NN",
              [("Placing", [1], [("Theme", [2, 3], 3), ("Goal", [4, 5, 6], 6)])])
    write_hrc(folder, 3, "get/VB the/DT cup/NN", [("Taking", [1], [("Theme", [2, 3], 3)])])
    got, _ = convert(tmp_path, vocabulary=None)
    assert describe(got["huric/en/R/1"]) == [("Being_located", "is", [("Theme", "cup", []), ("Source", "table", [])])]
    assert describe(got["huric/en/R/2"]) == [
        ("Placing", "put", [("Theme", "spoon", []), ("Goal", "drawer", []), ("Containing_object", "drawer", [])])]
    assert describe(got["huric/en/R/3"]) == [("Bringing", "get", [("Theme", "cup", [])])]
    # the original frame keeps HuRIC's lexical unit
    assert got["huric/en/R/1"].provenance.extra["frames"][0]["lexical_unit"] == [0, 1]


def test_phrases_inside_an_element_become_the_arguments_tage_gives_them(tmp_path):
    folder = tmp_path / "en" / "R"
    write_hrc(folder, 1, "carry/VB the/DT plate/NN to/TO the/DT bench/NN in/IN the/DT living/NN room/NN",
              [("Bringing", [1], [("Theme", [2, 3], 3), ("Goal", [4, 5, 6, 7, 8, 9, 10], 6)])])
    write_hrc(folder, 2, "take/VB the/DT bottle/NN of/IN milk/NN that/WDT is/VBZ on/IN the/DT table/NN in/IN the/DT kitchen/NN",
              [("Taking", [1], [("Theme", list(range(2, 14)), 3)])])
    write_hrc(folder, 3, "walk/VB to/TO the/DT chair/NN on/IN the/DT left/JJ side/NN of/IN the/DT sofa/NN",
              [("Motion", [1], [("Goal", list(range(2, 12)), 4)])])
    write_hrc(folder, 4, "follow/VB the/DT woman/NN in/IN front/NN of/IN you/PRP with/IN the/DT green/JJ scarf/NN "
                         "and/CC the/DT grey/JJ boots/NNS",
              [("Cotheme", [1], [("Cotheme", list(range(2, 16)), 3)])])
    got, report = convert(tmp_path, vocabulary=None)
    assert describe(got["huric/en/R/1"]) == [("Bringing", "carry", [
        ("Theme", "plate", []), ("Goal", "bench", []), ("coGoal", "living room", []), ("Area", "living room", [])])]
    # a Theme's phrase runs on through "of"; its first place is the Source, the second a coSource
    assert describe(got["huric/en/R/2"]) == [("Picking", "take", [
        ("Theme", "bottle of milk", []), ("Source", "table", []), ("coSource", "kitchen", []), ("Area", "kitchen", [])])]
    # "the left side of" is about the sofa
    assert describe(got["huric/en/R/3"]) == [("Motion", "walk", [("Goal", "chair", []), ("coGoal", "sofa", [])])]
    # a Cotheme keeps its description; each conjunct after "with" is a Category
    assert describe(got["huric/en/R/4"]) == [("Following", "follow", [
        ("Cotheme", "woman in front of you", []), ("Category", "green scarf", [("isColour", "green")]),
        ("Category", "grey boots", [("isColour", "grey")])])]
    assert report.nested == Counter({"Area": 2, "coGoal": 2, "Category": 2, "Source": 1, "coSource": 1})
    # --spans huric keeps HuRIC's constituents, one argument each
    whole, _ = convert(tmp_path, vocabulary=None, spans="huric")
    assert [a.type for a in whole["huric/en/R/1"].tasks[0].arguments] == ["Theme", "Goal"]


def test_a_mapping_without_nested_rules_reads_one_argument_per_element(tmp_path):
    folder = tmp_path / "en" / "R"
    write_hrc(folder, 1, "carry/VB the/DT plate/NN to/TO the/DT bench/NN in/IN the/DT kitchen/NN",
              [("Bringing", [1], [("Theme", [2, 3], 3), ("Goal", [4, 5, 6, 7, 8, 9], 6)])])
    data = json.loads((ROOT / "schemas/mappings/huric.json").read_text())
    del data["nested"]
    (tmp_path / "m.json").write_text(json.dumps(data))
    got, _ = convert(tmp_path / "en", vocabulary=None, mapping=tmp_path / "m.json")
    assert describe(got["huric/en/R/1"]) == [("Bringing", "carry", [("Theme", "plate", []), ("Goal", "bench", [])])]


@settings(max_examples=300, deadline=None)
@given(elements(), st.sampled_from(["Theme", "Goal", "Cotheme"]))
def test_arguments_read_inside_an_element_lie_in_it_after_its_head(case, arg_type):
    lang, tokens, fe = case
    mapping = load_mapping()
    sent = Sentence(tokens, mapping.language(lang), {t.id: i for i, t in enumerate(tokens)})
    head = find_head(sent, fe, Counter())
    span = tage_span(sent, fe, head, [])
    inside = {i - 1 for i in fe.token_ids}
    for a in nested_arguments(sent, fe, arg_type, span, head, mapping.nested, []):
        assert set(range(a.span.start, a.span.end + 1)) <= inside and a.span.start > span.end
        assert a.span.start <= a.head <= a.span.end
    for grown in (partitive_span(sent, fe, span), whole_span(sent, fe, span)):
        assert grown.start == span.start and grown.end >= span.end and grown.end in inside


def test_a_relative_clause_is_no_task_its_place_goes_to_the_antecedent(tmp_path):
    folder = tmp_path / "en" / "R"
    # HuRIC: Change_operational_state over "the radio", and a Being_located frame on "is" for "that is on the shelf"
    write_hrc(folder, 1, "switch/VB on/RP the/DT radio/NN that/WDT is/VBZ on/IN the/DT kitchen/NN shelf/NN",
              [("Change_operational_state", [1], [("Operational_state", [2], 2), ("Device", [3, 4], 4)]),
               ("Being_located", [6], [("Theme", [5], 5), ("Location", [7, 8, 9, 10], 10)])])
    # no antecedent argument before the pronoun: the clause stays a task
    write_hrc(folder, 2, "that/WDT is/VBZ on/IN the/DT shelf/NN",
              [("Being_located", [2], [("Theme", [1], 1), ("Location", [3, 4, 5], 5)])])
    got, report = convert(tmp_path, vocabulary=None)
    assert describe(got["huric/en/R/1"]) == [("Changing_operational_state", "switch", [
        ("Operational_state", "on", []), ("Device", "radio", []), ("Source", "kitchen shelf", [])])]
    assert got["huric/en/R/1"].provenance.extra["frames"][1]["task"] == 0  # folded into the first task
    assert [t.type for t in got["huric/en/R/2"].tasks] == ["Being_located"]
    assert report.relative == Counter({"folded into their antecedent's task": 1,
                                       "kept as a task (no antecedent argument)": 1})
