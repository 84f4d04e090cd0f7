"""`auto` encoder precision (issue 16): bfloat16 only where the CPU has AMX; AVX-512 alone, with or without
AVX512_BF16, measured slower in bfloat16 than in float32, so it gets float32."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from tage_data.errors import InputError  # noqa: E402
from tage_model import predict  # noqa: E402

AVX512 = {"avx2": True, "avx512_f": True, "avx512_bw": True, "avx512_vl": True}


@pytest.mark.parametrize("caps,expected", [
    ({**AVX512, "avx512_bf16": True, "amx_tile": True, "amx_bf16": True}, torch.bfloat16),  # Sapphire Rapids and later
    ({**AVX512, "avx512_bf16": True}, torch.float32),  # Cooper Lake, Zen 4: bfloat16 dot products, no matrix units
    (AVX512, torch.float32),  # the Xeon of issue 16
    ({"avx2": True}, torch.float32),
    ({}, torch.float32),  # a torch that cannot say
])
def test_auto_picks_bfloat16_only_with_amx(monkeypatch, caps, expected):
    monkeypatch.setattr(predict, "_cpu_capabilities", lambda: caps)
    monkeypatch.setattr(torch.backends.mkldnn, "is_available", lambda: True)
    assert predict.native_bfloat16() is (expected is torch.bfloat16)
    assert predict.encoder_dtype("auto") is expected
    # An explicit choice is never second-guessed.
    assert predict.encoder_dtype("bfloat16") is torch.bfloat16 and predict.encoder_dtype("float32") is torch.float32


def test_without_onednn_there_is_no_bfloat16_path(monkeypatch):
    monkeypatch.setattr(predict, "_cpu_capabilities", lambda: {**AVX512, "amx_tile": True, "amx_bf16": True})
    monkeypatch.setattr(torch.backends.mkldnn, "is_available", lambda: False)
    assert predict.encoder_dtype("auto") is torch.float32


def test_this_machine_is_read_without_error():
    assert isinstance(predict._cpu_capabilities(), dict)
    assert predict.encoder_dtype("auto") in (torch.float32, torch.bfloat16)
    with pytest.raises(InputError, match="unknown precision 'half'"):
        predict.encoder_dtype("half")
