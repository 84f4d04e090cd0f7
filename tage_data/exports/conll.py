"""CoNLL-style BIO files for one grounding layer: a token and its tag per line, a blank line between
instructions, ``# id = ...`` and ``# text = ...`` comments above each, as CoNLL-U does.

The first block of every file is a comment-only header naming the layer (``# vocabulary = tage-release@1``).
A token line always holds a tab, so a token ``#`` is never read as a comment.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..inventory import DEFAULT_VOCABULARY
from ..model import Instruction
from ..splitfiles import SplitWriter, by_split
from .common import ExportReport, export_folder, split_files, write_info

FORMAT = "conll"
SUFFIX = ".conll"
DROPS = ("the task layer (tasks, arguments, modifiers); every grounding layer but the chosen one; the text "
         "where it differs from the tokens joined by spaces; status, provenance, annotator, timestamps and notes. "
         "The split survives as the file name. Instructions without the chosen layer are skipped.")


@dataclass(frozen=True)
class Sentence:
    id: str
    tokens: tuple[str, ...]
    tags: tuple[str, ...]


def _sentence(ins: Instruction, vocabulary: str) -> tuple[str, str]:
    """(the file's header, the instruction's block); ``ValueError`` says why an instruction cannot be written."""
    layer = ins.layer(vocabulary)
    if layer is None:
        raise ValueError(f"no {vocabulary} grounding layer")
    if any(c in ins.id for c in "\t\r\n") or ins.id != ins.id.strip():
        raise ValueError("id holds a tab, a newline or surrounding spaces")
    if len(layer.tags) != len(ins.tokens) or any(not t or t != t.strip() or "\t" in t for t in layer.tags):
        raise ValueError("the layer does not have one plain tag per token")
    rows = "".join(f"{tok}\t{tag}\n" for tok, tag in zip(ins.tokens, layer.tags))
    return f"# vocabulary = {layer.vocabulary}\n\n", f"# id = {ins.id}\n# text = {' '.join(ins.tokens)}\n{rows}\n"


def export_conll(instructions: Iterable[Instruction], out: Path | str, *, vocabulary: str = DEFAULT_VOCABULARY,
                 inputs: Iterable[Path | str] = (), allow_empty: bool = False) -> ExportReport:
    """Write ``<split>.conll`` files; ``inputs`` (what ``instructions`` are read from) and ``allow_empty`` go to
    the output guard (:func:`common.export_folder`)."""
    report = ExportReport()
    with export_folder(out, FORMAT, report, inputs=inputs, allow_empty=allow_empty) as tmp:
        with SplitWriter(tmp) as files:
            for key, (header, block) in by_split(instructions, lambda ins: _sentence(ins, vocabulary), report):
                files.write(f"{key}{SUFFIX}", block, header)
        write_info(tmp, FORMAT, report, DROPS, vocabulary=vocabulary)
    return report


def read_conll(path: Path | str) -> Iterator[Sentence]:
    """The sentences of an export folder (or one ``.conll`` file)."""
    for file in split_files(Path(path), SUFFIX, FORMAT):
        yield from _read_file(file)


def _read_file(file: Path) -> Iterator[Sentence]:
    try:
        fh = open(file, encoding="utf-8", newline="\n")
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror}", file=str(file)) from None
    with fh:
        comments: dict[str, str] = {}
        tokens: list[str] = []
        tags: list[str] = []
        start = 1

        def finish() -> Sentence | None:
            if not tokens:
                return None  # a header (comments only)
            if "id" not in comments:
                raise InputError("sentence has no '# id = ...' comment", file=str(file), line=start)
            return Sentence(comments["id"], tuple(tokens), tuple(tags))

        for lineno, line in enumerate(fh, 1):
            line = line.rstrip("\n")
            if not line:
                if (s := finish()) is not None:
                    yield s
                comments, tokens, tags, start = {}, [], [], lineno + 1
                continue
            if "\t" not in line and line.startswith("# ") and not tokens:
                key, sep, value = line[2:].partition(" = ")
                if sep:
                    comments[key] = value
                continue
            parts = line.split("\t")
            if len(parts) != 2 or not parts[0] or not parts[1]:
                raise InputError(f"expected 'token<TAB>tag', found {line[:40]!r}", file=str(file), line=lineno,
                                 fix="one token and its BIO tag per line, a blank line between sentences")
            tokens.append(parts[0])
            tags.append(parts[1])
        if (s := finish()) is not None:
            yield s
