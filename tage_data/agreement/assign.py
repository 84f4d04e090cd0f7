"""``tage assign``: one annotation queue per annotator, with a seeded share of instructions given to several.

* **Which instructions are shared**: each instruction's rank is sha256(seed, id), so the choice depends on the
  seed and the id only — not on the order of the queue, and not on what else is in it: when the queue grows,
  the instructions already there keep their rank. The ``overlap`` share with the lowest ranks is shared.
* **With whom** (``mode``): ``all`` — every annotator gets every shared instruction (agreement of all pairs on
  the same instructions, and alpha over all coders); ``pairs`` — each shared instruction goes to two
  annotators, the pairs taken in turn so that every pair gets its share (cheaper: each shared instruction
  costs two annotations instead of one per annotator).
* **The rest** is dealt in rank order, each to the annotator with the least work so far (shared included).
* **Growing** (``keep``): an earlier assignment folder is extended, never redealt. Every annotator keeps what
  they were given, *as it is in their queue folder* (their work is carried over, not reset from the queue);
  new annotators join the shared instructions (mode ``all``); instructions new to the queue are shared and
  dealt as above among all annotators, new ones first in line for the rest as they have the least work.
  ``output`` may be the kept folder itself: everything else in it (the annotator's journals) is carried over.
  Save and close the annotator on every queue first.

The output folder holds one canonical corpus per annotator (``OUT/<name>/``) and ``assignment.json`` (every
instruction's annotators, and the history of rounds). Each queue's manifest describes its share, and its own
``assignment.json`` (which the annotator carries along when it saves) names the annotator and lists the shared
instructions with their co-annotators. The whole folder is replaced atomically.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
from collections import Counter
from collections.abc import Sequence
from itertools import combinations
from pathlib import Path

from ..atomic import atomic_directory
from ..corpus import MANIFEST, load_manifest_or_none, write_corpus
from ..errors import InputError, TageError
from ..model import Instruction
from ..output_guard import real_path
from .corpora import ASSIGNMENT_FILE, check_name, index_corpus

FORMAT = "tage-assignment/1"
MODES = ("all", "pairs")


def rank(seed: int, ident: str) -> bytes:
    return hashlib.sha256(f"{seed}\0{ident}".encode()).digest()


def _read_assignment(folder: Path) -> dict:
    file = folder / ASSIGNMENT_FILE
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("no assignment.json here: not a folder written by `tage assign`", file=str(folder),
                         fix="pass the folder an earlier `tage assign -o` wrote") from None
    except (OSError, ValueError) as e:
        raise InputError(f"unreadable assignment: {e}", file=str(file)) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("assigned"), dict):
        raise InputError(f"not a {FORMAT} assignment", file=str(file),
                         fix="pass the top folder of an assignment (not one annotator's queue)")
    return data


def _check_output(output: Path, keep: Path | None) -> None:
    if output.is_file():
        raise TageError(f"{output} is a file", fix="choose a folder for the queues")
    if not output.is_dir() or not any(output.iterdir()):
        return
    if (output / ASSIGNMENT_FILE).is_file():
        if keep is None or real_path(keep) != real_path(output):
            raise TageError(f"{output} already holds an assignment", fix=f"pass --keep {output} to extend it, or choose "
                            "a new folder")
        return
    raise TageError(f"refusing to replace {output}: it is not empty and holds no assignment",
                    fix="choose a new output folder, or remove it first")


def _extras(folder: Path) -> list[Path]:
    """Files of a corpus folder that are neither its manifest, its instruction files nor its assignment (e.g. an
    importer's repairs.jsonl): they travel with each queue, as the annotator carries them when it saves."""
    if not folder.is_dir():
        return []
    manifest = load_manifest_or_none(folder)
    listed = {f.path for f in manifest.files} if manifest else set()
    return [p for p in sorted(folder.iterdir()) if p.is_file() and not p.name.startswith(".")
            and p.name not in listed | {MANIFEST, ASSIGNMENT_FILE} and (manifest or p.suffix != ".jsonl")]


def assign_queue(queue: Path | str, annotators: Sequence[str], output: Path | str, *, overlap: float = 0.2,
                 seed: int = 0, mode: str = "all", keep: Path | str | None = None) -> dict:
    """Write one queue per annotator under ``output``; returns a summary (what each annotator got)."""
    queue, output = Path(queue), Path(output)
    keep = Path(keep) if keep is not None else None
    names = [check_name(a) for a in annotators]
    if not names:
        raise TageError("no annotators", fix="--annotators ana,ben,chi")
    if len(set(names)) != len(names):
        raise TageError(f"--annotators repeats a name: {','.join(names)}", fix="name every annotator once")
    if not 0.0 <= overlap <= 1.0:
        raise TageError(f"--overlap {overlap:g} is not a share between 0 and 1", fix="e.g. --overlap 0.2")
    if mode not in MODES:
        raise TageError(f"unknown --overlap-mode {mode!r}", fix=f"use one of {', '.join(MODES)}")
    if mode == "pairs" and len(names) < 2:
        raise TageError("--overlap-mode pairs needs at least two annotators", fix="--annotators ana,ben")
    _check_output(output, keep)

    queue_items = index_corpus(queue, lambda rec: rec.instruction)
    manifest = load_manifest_or_none(queue)
    queue_name = manifest.name if manifest else queue.stem

    previous: dict = {"assigned": {}, "rounds": []}
    kept_work: dict[str, dict[str, Instruction]] = {}
    if keep is not None:
        previous = _read_assignment(keep)
        if previous.get("overlap_mode", "all") != mode:
            raise TageError(f"the kept assignment shares in mode {previous.get('overlap_mode')!r}, not {mode!r}",
                            fix=f"rerun with --overlap-mode {previous.get('overlap_mode')}")
        missing = [n for n in previous.get("annotators", []) if n not in names]
        if missing:
            raise TageError(f"the kept assignment also has {', '.join(missing)}",
                            fix=f"list every kept annotator: --annotators {','.join([*previous['annotators'], *(n for n in names if n not in previous['annotators'])])}")
        for n in previous.get("annotators", []):
            if not (keep / n).is_dir():
                raise InputError(f"the queue of {n} is missing", file=str(keep / n),
                                 fix="restore it, or start a new assignment without --keep")
            kept_work[n] = index_corpus(keep / n, lambda rec: rec.instruction)

    assigned: dict[str, list[str]] = {i: list(v) for i, v in previous["assigned"].items()}
    order = {n: k for k, n in enumerate(names)}
    load = Counter({n: len(kept_work.get(n, {})) for n in names})
    new_names = [n for n in names if n not in kept_work]

    if mode == "all" and new_names:  # newcomers annotate the shared instructions too
        for ident, who in assigned.items():
            if len(who) >= 2 and ident in queue_items:
                who += new_names
                for n in new_names:
                    load[n] += 1

    new_ids = sorted((i for i in queue_items if i not in assigned), key=lambda i: rank(seed, i))
    n_shared = round(overlap * len(new_ids)) if len(names) >= 2 else 0
    pair_count = Counter(tuple(sorted(who, key=order.__getitem__)) for who in assigned.values() if len(who) == 2)
    pairs = list(combinations(names, 2))
    for ident in new_ids[:n_shared]:
        if mode == "all":
            who = list(names)
        else:
            who = list(min(pairs, key=lambda p: (pair_count[p], load[p[0]] + load[p[1]], pairs.index(p))))
            pair_count[tuple(who)] += 1
        assigned[ident] = who
        for n in who:
            load[n] += 1
    for ident in new_ids[n_shared:]:
        n = min(names, key=lambda a: (load[a], order[a]))
        assigned[ident] = [n]
        load[n] += 1

    given: dict[str, list[Instruction]] = {n: list(kept_work.get(n, {}).values()) for n in names}
    for ident in queue_items:  # queue order within each queue
        for n in assigned.get(ident, ()):
            if ident not in kept_work.get(n, {}):
                given[n].append(queue_items[ident])
    missing_from_queue = sum(1 for i in previous["assigned"] if i not in queue_items)

    shared_total = sum(1 for who in assigned.values() if len(who) >= 2)
    rounds = [*previous["rounds"], {"seed": seed, "overlap": overlap, "annotators": names,
                                    "new_instructions": len(new_ids), "shared": n_shared}]
    common = {"format": FORMAT, "queue": {"name": queue_name, "path": str(queue), "instructions": len(queue_items)},
              "annotators": names, "seed": seed, "overlap": overlap, "overlap_mode": mode, "rounds": rounds}
    summary = {"queue": str(queue), "instructions": len(queue_items), "new": len(new_ids), "shared_new": n_shared,
               "shared": shared_total, "kept": len(previous["assigned"]), "missing_from_queue": missing_from_queue,
               "annotators": []}
    carry = [p for p in sorted(output.iterdir()) if p.name not in {*names, ASSIGNMENT_FILE} and not p.name.startswith(".")] \
        if keep is not None and output.is_dir() and real_path(keep) == real_path(output) else []
    with atomic_directory(output) as tmp, tempfile.TemporaryDirectory() as staging:
        for n in names:
            ids = [ins.id for ins in given[n]]
            shared = {i: [m for m in assigned.get(i, ()) if m != n] for i in ids if len(assigned.get(i, ())) >= 2}
            own = Path(staging) / n / ASSIGNMENT_FILE
            own.parent.mkdir()
            own.write_text(json.dumps({**common, "annotator": n, "instructions": len(ids), "shared": shared},
                                      indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
            write_corpus(tmp / n, given[n], name=f"{queue_name}-{n}",
                         extra_files=[own, *_extras(keep / n if n in kept_work else queue)],
                         description=f"annotation queue of {n}: {len(ids)} instructions of {queue_name}, {len(shared)} "
                                     f"shared with other annotators (overlap {overlap:g}, mode {mode}, seed {seed}); "
                                     f"see {ASSIGNMENT_FILE}")
            summary["annotators"].append({"name": n, "instructions": len(ids), "shared": len(shared),
                                          "new": sum(1 for i in ids if i not in kept_work.get(n, {}))})
        (tmp / ASSIGNMENT_FILE).write_text(json.dumps({**common, "assigned": assigned}, ensure_ascii=False) + "\n",
                                           encoding="utf-8")
        for p in carry:
            (shutil.copytree if p.is_dir() else shutil.copy2)(p, tmp / p.name)
    return summary
