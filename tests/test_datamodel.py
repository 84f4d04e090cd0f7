import pytest
from pydantic import ValidationError

from tage_data.model import Instruction, Span, tokenize


def test_span_order_and_bounds():
    assert len(Span(start=2, end=4)) == 3
    with pytest.raises(ValueError):
        Span(start=3, end=2)
    with pytest.raises(ValueError):
        Span(start=-1, end=2)
    with pytest.raises(ValidationError, match="before its start"):
        Instruction.model_validate({"id": "a", "text": "go", "tokens": ["go"],
                                    "tasks": [{"span": {"start": 1, "end": 0}, "type": "Motion"}]})
    with pytest.raises(ValidationError):
        Instruction.model_validate({"id": "a", "text": "go", "tokens": ["go"],
                                    "tasks": [{"span": {"start": 0, "end": 0}, "type": "Motion", "colour": 1}]})


def test_tokens_may_not_hold_whitespace():
    with pytest.raises(ValidationError):
        Instruction(id="a", text="a b", tokens=("a b",))


def test_tokenize_is_whitespace_split():
    assert tokenize("  put\tthe  cup ") == ("put", "the", "cup")


def test_layer_lookup_by_name_or_key():
    from tage_data.model import GroundingLayer

    ins = Instruction(id="a", text="cup", tokens=("cup",), grounding=(GroundingLayer(vocabulary="v@2", tags=("B-cup",)),))
    assert ins.layer("v") is ins.layer("v@2") is ins.grounding[0]
    assert ins.layer("w") is None
