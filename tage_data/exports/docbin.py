"""spaCy ``DocBin`` files (``<split>.spacy``): one ``Doc`` per instruction, ready for ``spacy train``.

* the chosen grounding layer is ``doc.ents`` (one entity per BIO chunk, labelled with the class);
* ``doc.spans["tasks"]``: one span per task, labelled with its type, in order;
* ``doc.spans["arguments"]``: one span per argument in task order; the group's ``attrs["task"]`` gives
  each argument's task index;
* ``doc.spans["modifiers"]``: one span per modifier; ``attrs["argument"]`` gives its argument's index in
  the ``arguments`` group;
* every other grounding layer is ``doc.spans["grounding:<name@version>"]`` (chunks as labelled spans);
* ``doc.user_data["tage"]`` holds the rest: id, split, status, provenance (JSON), annotator, updated_at,
  notes, the layers in order with the span group of each (none for the one in ``doc.ents``), the text
  when it differs from the tokens joined by spaces, and the exact tags of any layer that is not
  well-formed BIO (its chunks cannot say it, e.g. an ``I-x`` with no ``B-x`` before it).

:func:`read_docbin` reads the files back to the same instructions. :func:`encode_docbins` and
:func:`decode_docbin` are the in-memory cores (instructions <-> the bytes of a ``.spacy`` file) that both wrap.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator
from functools import cache
from datetime import datetime
from pathlib import Path

from ..errors import InputError
from ..extras import require
from ..grounding import chunks
from ..inventory import DEFAULT_VOCABULARY
from ..model import Argument, GroundingLayer, Instruction, Modifier, Provenance, Span, Task
from ..splitfiles import by_split
from .common import ExportReport, check_replaceable, export_folder, span_outside, split_files, write_info

FORMAT = "spacy"
SUFFIX = ".spacy"
DROPS = ("nothing: every field of every instruction is kept (see docs/exports.md for where). Skipped: "
         "instructions with a span past their last token or a grounding layer of the wrong length.")
KEY = "tage"


@contextlib.contextmanager
def _entry_points_read_once():
    """srsly looks up its msgpack encoder/decoder entry points on *every* pack and unpack call (a scan of
    every installed distribution, about 1 ms each; a DocBin makes several calls per Doc). They cannot change
    while we run, so read them once for the duration of an export or import."""
    import srsly.msgpack as smp

    registries = [r for r in (getattr(smp, "msgpack_encoders", None), getattr(smp, "msgpack_decoders", None))
                  if r is not None and hasattr(r, "get_all")]
    for r in registries:
        snapshot = r.get_all()
        r.get_all = lambda snapshot=snapshot: dict(snapshot)  # instance attribute shadows the method
    try:
        yield
    finally:
        for r in registries:
            with contextlib.suppress(AttributeError):
                del r.get_all


@cache
def english_vocab():
    """One blank English vocabulary for all Docs (building spacy.blank("en") costs a tenth of a second)."""
    require("nlp", "spaCy DocBin files")
    import spacy

    return spacy.blank("en").vocab


def _layer_from_spans(n: int, spans) -> tuple[str, ...]:
    tags = ["O"] * n
    for s in spans:
        for i in range(s.start, s.end):
            tags[i] = ("B-" if i == s.start else "I-") + s.label_
    return tuple(tags)


def _chunk_spans(doc, tags):
    from spacy.tokens import Span as SpacySpan

    return [SpacySpan(doc, c.start, c.end + 1, label=c.label) for c in chunks(tags)]


def doc_of(ins: Instruction, vocab, ents_vocabulary: str = DEFAULT_VOCABULARY):
    from spacy.tokens import Doc
    from spacy.tokens import Span as SpacySpan

    n = len(ins.tokens)
    if (why := span_outside(ins)) is not None:
        raise ValueError(why)
    doc = Doc(vocab, words=list(ins.tokens), spaces=[True] * (n - 1) + [False] if n else [])
    meta = {"id": ins.id, "split": ins.split, "status": ins.status.value, "annotator": ins.annotator,
            "updated_at": ins.updated_at.isoformat() if ins.updated_at else None, "notes": list(ins.notes),
            "provenance": ins.provenance.model_dump_json() if ins.provenance is not None else None,
            "layers": [], "exact_tags": []}
    if ins.text != doc.text:
        meta["text"] = ins.text

    def span(x) -> SpacySpan:
        return SpacySpan(doc, x.span.start, x.span.end + 1, label=x.type)

    doc.spans["tasks"] = [span(t) for t in ins.tasks]
    doc.spans["arguments"] = [span(a) for t in ins.tasks for a in t.arguments]
    doc.spans["arguments"].attrs["task"] = [i for i, t in enumerate(ins.tasks) for _ in t.arguments]
    args = [a for t in ins.tasks for a in t.arguments]
    doc.spans["modifiers"] = [span(m) for a in args for m in a.modifiers]
    doc.spans["modifiers"].attrs["argument"] = [i for i, a in enumerate(args) for _ in a.modifiers]
    groups: list[str | None] = []  # per layer: its span group, None for the one in doc.ents
    exact: list[list[str] | None] = []
    for g in ins.grounding:
        if len(g.tags) != n:
            raise ValueError(f"grounding layer {g.vocabulary} has {len(g.tags)} tags for {n} tokens")
        spans = _chunk_spans(doc, g.tags)
        exact.append(None if _layer_from_spans(n, spans) == g.tags else list(g.tags))
        if None not in groups and ents_vocabulary in (g.vocabulary, g.vocabulary.split("@", 1)[0]):
            doc.ents = spans
            groups.append(None)
            continue
        name = f"grounding:{g.vocabulary}"
        if name in doc.spans:  # two layers of one vocabulary (the validator's TG406): keep both
            name = f"{name}#{len(groups)}"
        doc.spans[name] = spans
        groups.append(name)
    meta["layers"] = [[g.vocabulary, group] for g, group in zip(ins.grounding, groups)]
    meta["exact_tags"] = exact
    doc.user_data[KEY] = meta
    return doc


def instruction_of(doc) -> Instruction:
    meta = doc.user_data.get(KEY)
    if not isinstance(meta, dict):
        raise ValueError(f"the Doc has no user_data[{KEY!r}]: it was not written by `tage export spacy`")
    n = len(doc)

    def span(s) -> Span:
        return Span(start=s.start, end=s.end - 1)

    args = list(doc.spans.get("arguments", []))
    arg_task = list(doc.spans["arguments"].attrs.get("task", [])) if "arguments" in doc.spans else []
    mods = list(doc.spans.get("modifiers", []))
    mod_arg = list(doc.spans["modifiers"].attrs.get("argument", [])) if "modifiers" in doc.spans else []
    if len(arg_task) != len(args) or len(mod_arg) != len(mods):
        raise ValueError("span group attrs do not match the spans (task / argument indices)")
    arguments = [Argument(span=span(a), type=a.label_,
                          modifiers=tuple(Modifier(span=span(m), type=m.label_) for m, j in zip(mods, mod_arg) if j == i))
                 for i, a in enumerate(args)]
    tasks = tuple(Task(span=span(t), type=t.label_,
                       arguments=tuple(a for a, k in zip(arguments, arg_task) if k == ti))
                  for ti, t in enumerate(doc.spans.get("tasks", [])))
    layers = []
    for (name, group), exact in zip(meta["layers"], meta["exact_tags"]):
        if exact is not None:
            tags = tuple(exact)
        else:
            tags = _layer_from_spans(n, doc.ents if group is None else doc.spans[group])
        layers.append(GroundingLayer(vocabulary=name, tags=tags))
    return Instruction(
        id=meta["id"], text=meta.get("text", doc.text), tokens=tuple(t.text for t in doc), tasks=tasks,
        grounding=tuple(layers), split=meta["split"], status=meta["status"],
        provenance=Provenance.model_validate_json(meta["provenance"]) if meta["provenance"] is not None else None,
        annotator=meta["annotator"],
        updated_at=datetime.fromisoformat(meta["updated_at"]) if meta["updated_at"] else None,
        notes=tuple(meta["notes"]),
    )


def encode_docbins(instructions: Iterable[Instruction], report: ExportReport, *,
                   vocabulary: str = DEFAULT_VOCABULARY) -> dict[str, bytes]:
    """The in-memory core of :func:`export_docbin`: ``{split file stem: the bytes of its .spacy file}``."""
    vocab = english_vocab()  # first: it says which extra is missing
    from spacy.tokens import DocBin

    bins: dict[str, DocBin] = {}
    with _entry_points_read_once():
        for key, doc in by_split(instructions, lambda ins: doc_of(ins, vocab, vocabulary), report):
            bins.setdefault(key, DocBin(store_user_data=True)).add(doc)
        return {key: db.to_bytes() for key, db in bins.items()}


def decode_docbin(data: bytes, where: str) -> Iterator[Instruction]:
    """The in-memory core of :func:`read_docbin`: the instructions of one ``.spacy`` file's bytes."""
    vocab = english_vocab()  # first: it says which extra is missing
    from spacy.tokens import DocBin

    with _entry_points_read_once():
        try:
            db = DocBin().from_bytes(data)
        except ValueError as e:
            raise InputError(f"not a spaCy DocBin file: {e}", file=where) from None
        for i, doc in enumerate(db.get_docs(vocab), 1):
            try:
                yield instruction_of(doc)
            except (KeyError, ValueError, TypeError) as e:
                raise InputError(f"Doc {i} cannot be read back: {e}", file=where) from None


def export_docbin(instructions: Iterable[Instruction], out: Path | str, *, vocabulary: str = DEFAULT_VOCABULARY,
                  inputs: Iterable[Path | str] = (), allow_empty: bool = False) -> ExportReport:
    """Write ``<split>.spacy`` files; ``vocabulary`` names the grounding layer that becomes ``doc.ents``;
    ``inputs`` and ``allow_empty`` go to the output guard."""
    require("nlp", "spaCy DocBin files")
    import spacy

    check_replaceable(out, FORMAT, inputs)  # before the Docs are built
    report = ExportReport()
    files = encode_docbins(instructions, report, vocabulary=vocabulary)
    with export_folder(out, FORMAT, report, inputs=inputs, allow_empty=allow_empty) as tmp:
        for key, data in files.items():
            (tmp / f"{key}{SUFFIX}").write_bytes(data)
        write_info(tmp, FORMAT, report, DROPS, ents=vocabulary, spacy_version=spacy.__version__)
    return report


def read_docbin(path: Path | str) -> Iterator[Instruction]:
    """The instructions of an export folder (or one ``.spacy`` file)."""
    for file in split_files(Path(path), SUFFIX, FORMAT):
        try:
            data = file.read_bytes()
        except OSError as e:
            raise InputError(f"cannot read: {e.strerror}", file=str(file)) from None
        yield from decode_docbin(data, str(file))
