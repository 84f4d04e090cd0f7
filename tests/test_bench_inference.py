"""benchmarks/bench_inference.py's part timer: what it reports, and that it leaves the parser as it was."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

from tage_model.predict import Parser

from test_model import SAMPLES, _tiny_model, tiny_config

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("bench_inference", ROOT / "benchmarks" / "bench_inference.py")
bench_inference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_inference)


def _parser(*overrides: str) -> Parser:
    cfg = tiny_config(*overrides)
    model, tok, labels = _tiny_model(cfg)
    return Parser(model.eval(), tok, cfg, labels)


def test_part_timer_accounts_for_the_whole_parse_and_puts_everything_back():
    parser = _parser()
    texts = [" ".join(s.tokens) for s in SAMPLES]
    before = [(p.tasks, p.grounding) for p in parser.parse_many(texts)]
    with bench_inference.PartTimer(parser) as parts:
        whole = bench_inference.timed(lambda: [parser.parse(t) for t in texts])
    rows = parts.table(whole, len(texts))
    names = [name.strip() for name, _, _ in rows]
    for part in ("encoder", "task decoder", "task: LSTM cell", "task: BiLSTM", "argument decoder",
                 "build Instructions", "tokenise + collate", "grounding tags"):
        assert part in names, part
    by_name = {name.strip(): (ms, calls) for name, ms, calls in rows if name.strip() != "rest"}
    assert by_name["encoder"][1] == 1.0 and by_name["task: LSTM cell"][1] >= 1.0  # one EOS step at least
    # Children never take longer than their parent, so every "rest" is >= 0 (timers only add, up to noise).
    assert all(ms > -0.05 for name, ms, _ in rows), rows
    top = [ms for name, ms, _ in rows if name.startswith("  ") and not name.startswith("    ")]
    assert math.isclose(sum(top), rows[0][1], rel_tol=1e-6)  # the whole parse's children and rest add up
    # Nothing of the timer is left on the model, and the parses are the same as before.
    assert "forward" not in vars(parser.model.task_cell) and "encode" not in vars(parser.model)
    assert [(p.tasks, p.grounding) for p in parser.parse_many(texts)] == before


def test_part_timer_skips_parts_a_model_does_not_have():
    parser = _parser("model.kind=bio")
    with bench_inference.PartTimer(parser) as parts:
        whole = bench_inference.timed(parser.parse, "pick up the cup")
    names = [name.strip() for name, _, _ in parts.table(whole, 1)]
    assert "model.parse" in names and "task decoder" not in names  # the BIO baseline has no task decoder
