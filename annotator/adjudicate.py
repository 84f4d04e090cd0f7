"""``tage annotate --adjudicate A B [C ...] -o OUT``: the annotators' copies merged into OUT exactly as
``tage merge`` merges them (``tage_data.agreement.merge``), then OUT opened in the annotator with the
disagreements first. OUT is an ordinary merged corpus, journaled and saved in place like any other; running the
same command again continues in it rather than merging over the adjudication done so far."""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path

from tage_data.agreement.corpora import corpus_names
from tage_data.agreement.merge import REPORT_FILE, merge_corpora
from tage_data.corpus import MANIFEST
from tage_data.errors import TageError
from tage_data.model import Status

from .state import AnnotatorState
from .store import CorpusStore
from .versions import has_versions

_ALTERNATIVES = re.compile(rb'"alternatives"\s*:')  # a prefilter: only a merge record's lines hold it


def disagreements(store: CorpusStore) -> list[int]:
    """The instructions still to adjudicate: needs review, with several versions kept by the merge."""
    found = store.raw_matches(_ALTERNATIVES)
    candidates = range(len(store)) if found is None else sorted(found | set(store.overlay))
    return [i for i in candidates if store.status(i) is Status.needs_review and has_versions(store.get(i))]


def _merged_names(output: Path) -> list[str] | None:
    """The copies ``output`` was merged from (its merge.json), or None when it is no merge."""
    try:
        report = json.loads((output / REPORT_FILE).read_text(encoding="utf-8"))
        return [c["name"] for c in report["corpora"]]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def open_adjudication(corpora: Sequence[Path | str], output: Path | str, *, strategy: str = "agreed",
                      names: Sequence[str] = (), annotator: str | None = None) -> tuple[AnnotatorState, str]:
    """Merge ``corpora`` into ``output`` (unless it already is their merge: then carry on there) and open it
    with the disagreements first. Returns the state and a sentence saying what was done."""
    paths, output = [Path(p) for p in corpora], Path(output)
    if len(paths) < 2:
        raise TageError("adjudication needs at least two annotators' copies",
                        fix="tage annotate --adjudicate queues/ana queues/ben -o merged")
    names = corpus_names(paths, names)
    if (output / MANIFEST).exists():
        earlier = _merged_names(output)
        if earlier != names:
            what = f"a merge of {', '.join(earlier)}" if earlier else "a corpus"
            raise TageError(f"{output} holds {what}, not a merge of {', '.join(names)}",
                            fix="write the adjudication to a new folder with -o (or remove that one)")
        merged = None
    else:
        merged = merge_corpora(paths, output, strategy, names)
    state = AnnotatorState.open(output, annotator=annotator)
    try:
        first = disagreements(state.store)
        state.order_queue(first)
    except BaseException:
        state.close()
        raise
    todo = f"{len(first)} disagreement{'' if len(first) == 1 else 's'}"
    if merged is None:
        said = (f"continuing the adjudication in {output}: {todo} still to review, first in the queue (to merge "
                "the copies again, write to a new folder)")
    else:
        said = (f"merged {', '.join(names)} into {output} (strategy {merged.strategy}): {todo} to adjudicate, "
                f"first in the queue; {merged.agreed} agreed, {merged.single} from one annotator, "
                f"{merged.unannotated} not worked on")
    return state, said
