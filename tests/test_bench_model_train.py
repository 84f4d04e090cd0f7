"""benchmarks/bench_model_train.py's choice of the HuRIC commands it adds with --huric-half-a."""

from __future__ import annotations

import hashlib
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("bench_model_train", ROOT / "benchmarks" / "bench_model_train.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def _ins(id_: str, text: str, language: str | None = "en", tasks: bool = True, layer: bool = True,
         status: str = "done"):
    from tage_data.model import GroundingLayer, Instruction, Provenance, Span, Task

    tokens = tuple(text.split())
    return Instruction(id=id_, text=text, tokens=tokens, status=status,
                       tasks=(Task(span=Span(start=0, end=0), type="Motion"),) if tasks else (),
                       grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O",) * len(tokens)),) if layer else (),
                       provenance=Provenance(corpus="huric", extra={"language": language} if language else {}))


def _even(i: int) -> bool:
    return int(hashlib.sha256(f"h/{i}".encode()).hexdigest(), 16) % 2 == 0


def test_half_a_is_the_even_english_done_grounded_commands_the_release_lacks():
    evens = [i for i in range(40) if _even(i)][:6]
    odd = next(i for i in range(40) if not _even(i))
    release = [_ins("r/1", "go to the kitchen", None)]
    huric = [_ins(f"h/{evens[0]}", "Go to the kitchen"),  # in the release (case aside)
             _ins(f"h/{evens[1]}", "go to the bedroom"),  # the one kept
             _ins(f"h/{evens[2]}", "vai in cucina", language="it"),
             _ins(f"h/{evens[3]}", "look around", tasks=False),
             _ins(f"h/{evens[4]}", "go to the hall", layer=False),
             _ins(f"h/{evens[5]}", "go to the attic", status="needs_review"),
             _ins(f"h/{odd}", "go to the garage")]  # half B
    got = bench.huric_half_a(release, huric)
    assert [(i.id, i.split) for i in got] == [(f"h/{evens[1]}", "huric_a")]
