"""The class names of a detector vocabulary (tage_data/class_names.py) and the grounding head's lexicon prior
(tage_model/lexicon.py)."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")
torch.set_num_threads(1)

from tage_data.errors import InputError  # noqa: E402
from tage_model.checkpoint import build_model, init_from, load_model, save_model  # noqa: E402
from tage_model.config import load_config  # noqa: E402
from tage_model.data import Labels, collate, example_from_text  # noqa: E402
from tage_model.encoders import load_encoder, load_tokenizer  # noqa: E402
from tage_data.class_names import class_names  # noqa: E402
from tage_model.lexicon import LEXICON_FILE, ClassLexicon  # noqa: E402

VOCAB = "tage-release@1"


def _lexicon(names: dict[str, tuple[str, ...]]) -> ClassLexicon:
    return ClassLexicon(VOCAB, {tuple(name.split()): classes for name, classes in names.items()})


def test_class_names_take_the_lexicons_of_the_vocabularies_that_map_onto_a_class():
    names = class_names(VOCAB)
    # tage-release's classes have no lexicon of their own; alfred-objects' CD maps from tage-release's cd.
    assert ("cd",) in names["cd"] and ("disc",) in names["cd"] and ("compact", "disc") in names["cd"]
    assert ("alarm", "clock") in names["alarm_clock"]  # the class name, "_" read as a space
    assert all(w == w.lower() for forms in names.values() for words in forms for w in words)


def test_find_takes_the_longest_name_at_each_place_without_overlaps():
    lexicon = _lexicon({"alarm": ("alarm_clock",), "alarm clock": ("alarm_clock", "clock"), "clock": ("clock",),
                        "cd": ("cd",)})
    tokens = "Bring the ALARM clock and the CD. then the clock alarm".split()
    assert lexicon.find(tokens) == [(2, 3, ("alarm_clock", "clock")), (6, 6, ("cd",)), (9, 9, ("clock",)),
                                    (10, 10, ("alarm_clock",))]
    assert lexicon.find([]) == [] and _lexicon({}).find(["cd"]) == []


def test_tag_positions_mark_the_first_word_of_a_name_b_and_the_rest_i():
    labels = Labels.default(VOCAB)
    lexicon = _lexicon({"alarm clock": ("alarm_clock", "clock"), "cd": ("cd",)})
    at = lexicon.tag_positions([["the", "alarm", "clock"], ["a", "cd"]], labels.tags)  # (X, 3)
    on = {(b, n, labels.tags[k]) for b, n, k in at.tolist()}
    assert on == {(0, 1, "B-alarm_clock"), (0, 1, "B-clock"), (0, 2, "I-alarm_clock"), (0, 2, "I-clock"),
                  (1, 1, "B-cd")}
    assert len(at) == len(on) and lexicon.tag_positions([["nothing"]], labels.tags).shape == (0, 3)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from(["the", "cd", "alarm", "clock", "table", "coffee", "Table.", "of", "disc"]),
                max_size=12))
def test_found_names_are_names_of_the_lexicon_in_order_and_apart(tokens):
    lexicon = ClassLexicon.of(VOCAB)
    found = lexicon.find(tokens)
    ends = [-1] + [e for _, e, _ in found]
    for (start, end, classes), before in zip(found, ends):
        assert before < start <= end < len(tokens)
        words = tuple(t.lower().strip(".") for t in tokens[start: end + 1])
        assert lexicon.phrases[words] == classes


def _model(*overrides):
    cfg = load_config(None, ["encoder.name=tiny", "model.hidden=32", "model.attention=16", "model.type_dim=8",
                             *overrides])
    torch.manual_seed(0)
    labels = Labels.default(VOCAB)
    return build_model(cfg, load_encoder(cfg.encoder), labels), load_tokenizer(cfg.encoder), cfg, labels


def _tags(model, tok, text):
    model.eval()
    return model.parse(collate([example_from_text(text)], tok))[0]["tags"]


def test_the_lexicon_bias_grounds_a_named_class_and_nothing_else():
    model, tok, cfg, labels = _model("model.lexicon=true")
    text = "put the cd on the coffee table near me"
    with torch.no_grad():
        model.lexicon_bias.fill_(100.0)  # far above the random head's logits
    tags = [labels.tags[t] for t in _tags(model, tok, text)]
    assert tags[2] == "B-cd" and tags[5:7] == ["B-table", "I-table"]
    with torch.no_grad():
        model.lexicon_bias.fill_(0.0)
    plain, *_ = _model()  # the same seed: the same weights, without the prior
    assert _tags(model, tok, text) == _tags(plain, tok, text)
    assert "lexicon_bias" not in dict(plain.named_parameters())


def test_the_lexicon_bias_is_learned(tmp_path):
    model, tok, cfg, labels = _model("model.lexicon=true")
    from tage_model.data import encode_instruction
    from tage_data.model import Argument, GroundingLayer, Instruction, Span, Task

    tokens = ("pick", "up", "the", "cd")
    ins = Instruction(id="x/1", text=" ".join(tokens), tokens=tokens, split="train",
                      tasks=(Task(span=Span(start=0, end=1), type="Picking",
                                  arguments=(Argument(span=Span(start=3, end=3), type="Theme"),)),),
                      grounding=(GroundingLayer(vocabulary=VOCAB, tags=("O", "O", "O", "B-cd")),))
    model.train()
    model(collate([encode_instruction(ins, labels)], tok))["loss"].backward()
    assert model.lexicon_bias.grad[0] < 0  # a higher bias on B-cd lowers the loss; I- has no match here
    assert model.lexicon_bias.grad[1] == 0


def test_a_lexicon_model_keeps_its_names_across_saving_and_loading(tmp_path):
    model, tok, cfg, labels = _model("model.lexicon=true")
    model.lexicon = _lexicon({"cd": ("cd",), "thing": ("box", "cd")})  # not the installed names
    with torch.no_grad():
        model.lexicon_bias.fill_(50.0)
    save_model(tmp_path / "m", model, cfg, labels, tok)
    loaded, *_ = load_model(tmp_path / "m")
    assert loaded.lexicon.phrases == model.lexicon.phrases and loaded.lexicon.vocabulary == labels.vocabulary
    text = "take the thing and the cd"
    assert _tags(loaded, tok, text) == _tags(model, tok, text)
    assert labels.tags[_tags(loaded, tok, text)[2]] in ("B-box", "B-cd")

    data = json.loads((tmp_path / "m" / LEXICON_FILE).read_text())
    data["names"].append({"name": "ufo", "classes": ["flying_saucer"]})
    (tmp_path / "m" / LEXICON_FILE).write_text(json.dumps(data))
    with pytest.raises(InputError, match="flying_saucer are not its"):
        load_model(tmp_path / "m")
    (tmp_path / "m" / LEXICON_FILE).write_text("{not json")
    with pytest.raises(InputError, match="not a lexicon file"):
        load_model(tmp_path / "m")
    (tmp_path / "m" / LEXICON_FILE).unlink()
    with pytest.raises(InputError, match="lexicon.json is missing"):
        load_model(tmp_path / "m")


def test_a_model_without_the_lexicon_writes_no_lexicon_file(tmp_path):
    model, tok, cfg, labels = _model()
    save_model(tmp_path / "m", model, cfg, labels, tok)
    assert not (tmp_path / "m" / LEXICON_FILE).exists()
    assert load_model(tmp_path / "m")[0].lexicon is None


def test_the_lexicon_is_part_of_the_architecture(tmp_path):
    model, tok, cfg, labels = _model()
    save_model(tmp_path / "m", model, cfg, labels, tok)
    other, _, other_cfg, _ = _model("model.lexicon=true")
    with pytest.raises(InputError, match="model.lexicon=False"):
        init_from(other, tmp_path / "m", other_cfg, labels)


def test_the_baseline_has_no_lexicon_prior():
    with pytest.raises(InputError, match="not of the baseline"):
        _model("model.kind=bio", "model.lexicon=true")
