"""On-the-fly suggestions (``tage annotate --model DIR``): a model's suggestion layer for an opened instruction
that has none, made in a worker thread so that the instruction screen never waits for it.

The model is loaded on the first request (in that thread too); requests run one at a time (one model, one
lock), and what comes back is handed to :meth:`annotator.state.AnnotatorState.add_suggestions` on the UI
thread. Tests give :class:`Suggester` a plain function instead of a model folder.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

from tage_data.errors import InputError
from tage_data.extras import require
from tage_data.model import Instruction, Status
from tage_data.suggestions import SuggestionLayer

Suggest = Callable[[Instruction], SuggestionLayer]

# what a model suggests for: an instruction nobody finished (preannotate suggests for todo ones only;
# an opened in-progress one without suggestions gets them too)
SUGGESTED_STATUSES = frozenset({Status.todo, Status.in_progress})


def model_suggest(model_dir: Path) -> Suggest:
    """The suggestion layer of tage_model's parser for ``model_dir``, loaded on the first call."""
    parser = None

    def suggest(ins: Instruction) -> SuggestionLayer:
        nonlocal parser
        if parser is None:
            from tage_model.predict import Parser

            parser = Parser.from_pretrained(model_dir)
        return parser.parse_scored([" ".join(ins.tokens)], [ins.id])[0][1]

    return suggest


def check_model_dir(model_dir: Path) -> Path:
    """``--model DIR`` before the UI starts: the model extra is installed and DIR is a model folder."""
    require("model", "tage annotate --model")
    if not Path(model_dir).is_dir():
        raise InputError("not a model folder", file=str(model_dir),
                         fix="give the folder tage train wrote the model to (e.g. runs/household/best)")
    return Path(model_dir)


class Suggester:
    def __init__(self, suggest: Suggest, name: str = "model"):
        self.suggest, self.name = suggest, name
        self._lock = threading.Lock()
        self.asked: set[int] = set()  # instructions a request was made for in this session (asked once each)

    def wanted(self, index: int, ins: Instruction | None) -> bool:
        """Should instruction ``index`` (just opened) be suggested for?"""
        return (ins is not None and ins.suggestions is None and ins.status in SUGGESTED_STATUSES and bool(ins.tokens)
                and index not in self.asked)

    def __call__(self, ins: Instruction) -> SuggestionLayer:
        """The layer for ``ins`` (in a worker thread; one request at a time)."""
        with self._lock:
            return self.suggest(ins)
