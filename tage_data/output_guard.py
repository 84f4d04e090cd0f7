"""The one guard every command that writes a folder goes through.

:func:`corpus.write_corpus` and :func:`exports.common.export_folder` build their output inside
:func:`guarded_output`, so no command can write around it. Before any work is done it refuses

* an output that is, or holds, one of the command's inputs (``tage split DIR/dev.jsonl -o DIR`` would replace
  the folder that holds its own input);
* an output that is a file, a symbolic link, or a folder that is not an earlier output of the same kind: a
  folder is an earlier output when it holds its kind's marker (``manifest.json`` for a corpus, ``export.json``
  naming the format for an export), and an empty folder may always be written;

and, once everything (reports included) is built in the temp folder, before the one swap, it refuses

* an output with no instructions over one that holds some, unless ``allow_empty`` (``--allow-empty``);
* an output that holds a corpus file the writer read while building it: the net under a command that does not
  name its inputs (every corpus reader, :func:`corpus.corpus_files`, says what it read).

The swap itself is :func:`atomic.atomic_directory`: it keeps the target's mode, removes the temp folders that
killed runs of ours left, and never turns a failure after a successful swap into a failed write. An ``OSError``
while building (a read-only folder, a full disk) becomes one :class:`~tage_data.errors.InputError` naming the
output. docs/safe-io.md says all of this for users.
"""

from __future__ import annotations

import contextlib
import errno
import os
from collections.abc import Callable, Iterable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path

from .atomic import atomic_directory, recover_directory, refuse_a_link
from .errors import InputError, TageError


@dataclass(frozen=True)
class OutputKind:
    """What a command writes, and how to tell an earlier output of it."""

    what: str  # "tagE corpus folder", "`tage export conll` output"
    marker: str  # the file every output of this kind holds
    held: Callable[[Path], int]  # instructions an earlier output holds; InputError when the folder is not one


def real_path(path: Path | str) -> Path:
    """The path with every link followed; unlike ``Path.resolve`` it never raises on a link loop."""
    return Path(os.path.realpath(path))


def check_output(target: Path | str, kind: OutputKind, inputs: Iterable[Path | str] = ()) -> int:
    """Refuse, before any work, an output that must not be written (see the module docstring). Returns how many
    instructions the output holds now: 0 when it is missing or empty."""
    target = Path(target)
    try:
        recover_directory(target)  # a swap killed between its renames: the previous version is put back first
    except OSError as e:
        raise write_error(e, target) from None
    refuse_a_link(target)
    fix = "choose a new output folder (-o)"
    for inp in inputs:
        inp = Path(inp)
        real_in, real_out = real_path(inp), real_path(target)
        if real_in == real_out or real_out in real_in.parents:
            what = "is the input" if real_in == real_out else f"holds the input {inp}"
            raise InputError(f"refusing to write: the output {what}, and replacing it would lose it",
                             file=str(target), fix=f"{fix} outside the input; inputs are only read")
    if not target.exists():
        return 0
    if not target.is_dir():
        raise InputError(f"refusing to replace a file with a {kind.what}", file=str(target), fix=fix)
    try:
        empty = not any(target.iterdir())
    except OSError as e:
        raise InputError(f"cannot look into the output folder: {e.strerror}", file=str(target), fix=fix) from None
    if empty:
        return 0
    if not (target / kind.marker).exists():
        raise InputError(f"refusing to replace a folder that is not an earlier {kind.what} (it holds no "
                         f"{kind.marker})", file=str(target),
                         fix=f"{fix}, or delete the folder yourself if it may go")
    try:
        return kind.held(target)
    except InputError as e:
        raise InputError(f"refusing to replace a folder that is not an earlier {kind.what}: {e.message}",
                         file=str(target), fix=f"{fix}, or delete the folder yourself if it may go") from None


# --- what the writer read, for the check before the swap -----------------------------------------------------

@dataclass
class _Reads:
    files: list[Path] = field(default_factory=list)


_READS: ContextVar[_Reads | None] = ContextVar("tage_output_guard_reads", default=None)


def note_read(path: Path | str) -> None:
    """Called by every corpus reader for each file it opens; the guard of a write under way checks them."""
    reads = _READS.get()
    if reads is not None:
        reads.files.append(Path(path))


def _check_reads(reads: _Reads, target: Path) -> None:
    real_out = real_path(target)
    for f in reads.files:
        real = real_path(f)
        if real == real_out or real_out in real.parents:
            raise InputError(f"refusing to replace the output: it holds {f}, which this command read to build it",
                             file=str(target), fix="choose a new output folder (-o) outside the input; inputs are "
                                                   "only read")


# --- the guarded write ----------------------------------------------------------------------------------------

_FIXES = {errno.EACCES: "choose an output folder you can write to, or change its permissions",
          errno.EPERM: "choose an output folder you can write to, or change its permissions",
          errno.EROFS: "the disk is mounted read-only: choose an output folder on another disk",
          errno.ENOSPC: "free some space on that disk, or write elsewhere",
          errno.EDQUOT: "free some space (your disk quota is used up), or write elsewhere"}


def write_error(e: OSError, target: Path, tmp: Path | None = None) -> InputError:
    """One clear message for an OSError met while building ``target`` in ``tmp``: a file of the temp folder is
    named as the file of the output it becomes."""
    fix = _FIXES.get(e.errno or 0, "check the output folder and the disk, then run it again")
    name = str(e.filename) if e.filename else None
    if tmp is not None and name is not None and (name == str(tmp) or name.startswith(str(tmp) + os.sep)):
        name = str(target / os.path.relpath(name, tmp))
    elif name is None or name.startswith(str(target.parent / f".{target.name}.")):  # a temp name of the swap
        name = str(target)
    inside = name == str(target) or name.startswith(str(target) + os.sep)
    if not inside:  # something else the writer used, e.g. an input a library opened
        return InputError(f"cannot use this file: {e.strerror or e}", file=name)
    return InputError(f"cannot write the output: {e.strerror or e}", file=name, fix=fix)


@contextlib.contextmanager
def guarded_output(target: Path | str, kind: OutputKind, *, count: Callable[[], int],
                   inputs: Iterable[Path | str] = (), allow_empty: bool = False) -> Iterator[Path]:
    """A temp folder for the writer to fill, swapped in over ``target`` once the block succeeds and every check
    holds. ``count()`` says how many instructions the writer wrote, asked once the block is done."""
    target = Path(target)
    held = check_output(target, kind, inputs)
    reads = _Reads()
    token = _READS.set(reads)
    try:
        with atomic_directory(target) as tmp:
            try:
                yield tmp
            except OSError as e:
                raise write_error(e, target, tmp) from None
            written = count()
            if written == 0 and held and not allow_empty:
                raise InputError(f"the new output holds no instructions: refusing to replace {target}, which "
                                 f"holds {held}", file=str(target),
                                 fix="check the input (the right file? rows under its header?), or pass "
                                     "--allow-empty to replace it with an empty one")
            _check_reads(reads, target)
    except TageError:
        raise
    except OSError as e:
        raise write_error(e, target) from None
    finally:
        _READS.reset(token)
