"""``tage preannotate``: a model's suggestions for every ``todo`` instruction of a corpus.

Only ``todo`` instructions get a suggestion layer; ``in_progress``, ``done`` and ``needs_review`` ones are
copied as they are, layer and all. A ``todo`` instruction that already carries suggestions of this model (the
same sha256 of its weights) is skipped; one carrying another model's gets this model's instead.

The output is one atomic corpus write (:func:`tage_data.corpus.write_corpus`, through its output guard: never
over the input, checked before any parsing), keeping the input's files and manifest fields. On the way,
suggestions are appended batch by batch to a scratch folder beside the output (``.OUT.preannotate/``, one file
per process and run); a run that is stopped leaves it behind, and the same command picks up where it stopped. The scratch is tied to the model's sha256 and the input's content: for
another model or input it is started afresh. It goes once the output is written.

Under ``torchrun --nproc_per_node=N -m tage_data.cli preannotate ...`` each process loads the model, takes every
N-th of the instructions still to suggest, and writes its scratch file; rank 0 then merges all of them into the
one write. The processes must share the output's file system.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from tage_data.corpus import CORPUS_OUTPUT, iter_records, load_manifest_or_none, sha256_file, write_corpus
from tage_data.errors import InputError
from tage_data.model import Status
from tage_data.output_guard import check_output
from tage_data.suggestions import (SuggestionModel, dump_layer, load_layer,
                                   with_suggestions)

from .distributed import barrier, setup

RUN_FILE = "run.json"


@dataclass
class Report:
    out: Path
    model: SuggestionModel
    instructions: int = 0
    todo: int = 0
    other_status: int = 0  # in_progress / done / needs_review: never touched
    already: int = 0  # todo, with this model's suggestions already
    empty: int = 0  # todo with no tokens: nothing to suggest
    resumed: int = 0  # suggested by an earlier, stopped run (from the scratch folder)
    suggested: int = 0  # suggested by this run, all processes together
    processes: int = 1
    seconds: float = 0.0  # wall time of the parsing, all processes in parallel

    @property
    def per_second(self) -> float:
        return self.suggested / self.seconds if self.seconds else 0.0

    def as_dict(self) -> dict:
        return {"out": str(self.out), "model": {"name": self.model.name, "sha256": self.model.sha256,
                                                 "calibrated": self.model.calibrated},
                "instructions": self.instructions, "todo": self.todo, "other_status": self.other_status,
                "already": self.already, "empty": self.empty, "resumed": self.resumed, "suggested": self.suggested,
                "processes": self.processes, "seconds": round(self.seconds, 2),
                "instructions_per_second": round(self.per_second, 1)}


@dataclass(frozen=True)
class Pending:
    index: int  # position in the corpus stream
    id: str
    text: str


def scratch_folder(out: Path) -> Path:
    return out.parent / f".{out.name}.preannotate"


def corpus_fingerprint(corpus: Path) -> str:
    """Changes when any instruction file of the corpus does (its manifest's sha256 list, or the file's)."""
    manifest = load_manifest_or_none(corpus)
    if manifest is None:
        return sha256_file(corpus)
    listing = "\n".join(f"{f.path} {f.sha256}" for f in manifest.files)
    return hashlib.sha256(listing.encode()).hexdigest()


def _scan(corpus: Path, sha256: str, report: Report) -> list[Pending]:
    pending = []
    for i, rec in enumerate(iter_records(corpus)):
        ins = rec.instruction
        report.instructions += 1
        if ins.status is not Status.todo:
            report.other_status += 1
            continue
        report.todo += 1
        layer = ins.suggestions
        if layer is not None and layer.model.sha256 == sha256:
            report.already += 1
        elif not ins.tokens:
            report.empty += 1
        else:
            pending.append(Pending(i, ins.id, " ".join(ins.tokens)))
    return pending


def _prepare_scratch(folder: Path, run: dict) -> None:
    """Keep a scratch folder of the same run (model and input); anything else there is started afresh."""
    try:
        same = json.loads((folder / RUN_FILE).read_text(encoding="utf-8")) == run
    except (OSError, ValueError):
        same = False
    if not same:
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        (folder / RUN_FILE).write_text(json.dumps(run) + "\n", encoding="utf-8")


def _read_scratch(folder: Path) -> dict[int, tuple[str, dict]]:
    """index -> (id, layer as JSON data) of every complete line (a line cut short by a kill is ignored)."""
    done: dict[int, tuple[str, dict]] = {}
    for part in sorted(folder.glob("part-*.jsonl")):
        with open(part, "rb") as f:
            for line in f:
                try:
                    d = json.loads(line)
                    done[int(d["i"])] = (d["id"], d["suggestions"])
                except (ValueError, KeyError, TypeError):
                    continue
    return done


def _progress(enabled: bool):
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[rate]}"),
                    TimeElapsedColumn(), TimeRemainingColumn(), console=Console(stderr=True), disable=not enabled)


def preannotate(corpus: Path | str, model_dir: Path | str, out: Path | str, *, batch_size: int = 64,
                checkpoint_every: int = 1024, threads: int = 1, precision: str = "auto", name: str | None = None,
                progress: bool = True, log=None) -> Report | None:
    """Fill the suggestion layers of ``corpus``'s todo instructions with the model in ``model_dir``; write ``out``.

    Returns the report on rank 0 (None on the other ranks). ``checkpoint_every``: instructions per scratch write
    (what a stopped run loses at most, per process); ``threads``: torch threads per process (0: torch's default),
    one by default: more processes use more cores better than more threads (docs/model.md)."""
    from .predict import Parser

    corpus, out = Path(corpus), Path(out)
    if not corpus.exists():
        raise InputError("no such corpus", file=str(corpus), fix="give a corpus folder (or .jsonl) to pre-annotate")
    check_output(out, CORPUS_OUTPUT, inputs=[corpus])  # refused now, not after hours of parsing
    rank, world, device = setup(timeout_minutes=24 * 60)  # a big queue: the slowest shard may take hours
    main = rank == 0
    log = (log or (lambda s: print(s, file=sys.stderr))) if main else (lambda s: None)

    parser = Parser.from_pretrained(model_dir, threads=threads or None, precision=precision)
    parser.model.to(device)
    identity = parser.identity(name)
    report = Report(out, identity, processes=world)
    pending = _scan(corpus, identity.sha256, report)

    scratch = scratch_folder(out)
    if main:
        _prepare_scratch(scratch, {"model": identity.sha256, "corpus": corpus_fingerprint(corpus)})
    barrier(world)
    done = _read_scratch(scratch)
    barrier(world)  # every process has read the same scratch before any adds to it: the shards agree
    report.resumed = sum(1 for p in pending if p.index in done)
    todo = [p for p in pending if p.index not in done]
    shard = sorted(todo[rank::world], key=lambda p: len(p.text.split()))  # similar lengths pad less
    if main and report.resumed:
        log(f"resuming: {report.resumed} instructions were suggested by a stopped run")

    start = time.monotonic()
    part = scratch / f"part-{rank}-{uuid.uuid4().hex[:8]}.jsonl"
    with _progress(main and progress) as bar, open(part, "a", encoding="utf-8") as f:
        what = "suggesting" + (f" (rank 0 of {world})" if world > 1 else "")
        task = bar.add_task(what, total=len(shard), rate="")
        for k in range(0, len(shard), checkpoint_every):
            chunk = shard[k: k + checkpoint_every]
            scored = parser.parse_scored([p.text for p in chunk], [p.id for p in chunk], batch_size, model=identity)
            for p, (_, layer) in zip(chunk, scored):
                f.write(json.dumps({"i": p.index, "id": p.id, "suggestions": dump_layer(layer)},
                                   separators=(",", ":")) + "\n")
            f.flush()
            os.fsync(f.fileno())
            done_here = k + len(chunk)
            bar.update(task, completed=done_here, rate=f"{done_here / (time.monotonic() - start):.0f}/s")
    barrier(world)
    report.seconds = time.monotonic() - start
    if main:
        layers = _read_scratch(scratch)
        report.suggested = sum(1 for p in pending if p.index in layers) - report.resumed
        _write(corpus, out, layers)
        shutil.rmtree(scratch, ignore_errors=True)
    barrier(world)  # the others end once the one write is done
    return report if main else None


def _write(corpus: Path, out: Path, layers: dict[int, tuple[str, dict]]) -> None:
    """Stream the corpus again into one atomic write, each suggested instruction with its new layer, every
    instruction in the file it came from."""
    manifest = load_manifest_or_none(corpus)
    split_of = {f.path: f.split for f in manifest.files} if manifest else {}
    current: dict[str, str] = {}

    def instructions():
        for i, rec in enumerate(iter_records(corpus)):
            ins = rec.instruction
            current["file"] = rec.file.name
            if i in layers and ins.status is Status.todo:
                ident, data = layers[i]
                if ident != ins.id:
                    raise InputError(f"instruction {i + 1} is {ins.id}, the suggestions were made for {ident}",
                                     file=str(rec.file), line=rec.line, fix="run tage preannotate again")
                try:
                    ins = with_suggestions(ins, load_layer(data))
                except ValidationError as e:
                    raise InputError(f"unreadable suggestions for {ins.id}: {e.errors()[0]['msg']}",
                                     file=str(scratch_folder(out)), fix="remove that folder and run again") from None
            yield ins

    def file_of(_: int, ins) -> tuple[str, str | None]:
        return current["file"], split_of.get(current["file"], ins.split)

    fields = {}
    if manifest is not None:
        fields = {k: getattr(manifest, k) for k in ("version", "description", "license", "citation", "homepage")}
    write_corpus(out, instructions(), name=manifest.name if manifest else corpus.stem, inputs=[corpus],
                 file_of=file_of if manifest else None, **fields)
