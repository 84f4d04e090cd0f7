"""Atomic writes: a reader sees the old file or folder or the new one, never half of either.

Both writers build beside the target under a temp name of ours, ``.NAME.tage-<pid>-<random>.tmp``, and rename it
over the target once it is complete. The name says whose it is: a run that was killed leaves its temp file or
folder behind, and the next write of the same target removes it once no process of that pid runs (a temp name
of a live process, or one that is not ours, is never touched).

Once the new version is in place the write has succeeded, whatever happens next: removing the previous version
or syncing the parent folder can still fail (a read-only folder whose parent is writable, say), and that is
logged as a warning on the ``tage_data`` logger, never raised. A folder keeps its permissions across the swap.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import os
import re
import secrets
import shutil
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from .errors import InputError

log = logging.getLogger("tage_data")

TAG = "tage"
_LEFTOVER = re.compile(rf"\.{TAG}-(?P<pid>\d+)-[0-9a-f]+\.tmp")


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def temp_name(path: Path) -> Path:
    """A fresh temp name of ours beside ``path``."""
    return path.with_name(f".{path.name}.{TAG}-{os.getpid()}-{secrets.token_hex(4)}.tmp")


def _running(pid: int) -> bool:
    if pid == os.getpid():
        return True  # another write of this process (a worker thread) may be under way
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # another user's process: alive
    return True


def remove_leftovers(path: str | os.PathLike) -> list[Path]:
    """Remove the temp files and folders that killed runs of ours left beside ``path``; returns what was removed."""
    path = Path(path)
    prefix = f".{path.name}."
    removed: list[Path] = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(prefix):
            continue
        m = _LEFTOVER.fullmatch(entry.name[len(prefix) - 1:])
        if m is None or _running(int(m["pid"])):
            continue
        leftover = Path(entry.path)
        try:
            if entry.is_dir(follow_symlinks=False):
                _remove_tree(leftover)
            else:
                leftover.unlink()
        except OSError as e:
            log.warning(f"could not remove {leftover}, left by a run that was stopped: {e.strerror or e}; "
                        "remove it yourself")
            continue
        removed.append(leftover)
    return removed


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", encoding: str | None = "utf-8", newline: str | None = None) -> Iterator[IO]:
    """Write to a temp file beside ``path``; on success fsync and rename it over ``path``. The file keeps the
    mode of the one it replaces; a new one gets what ``open()`` would give it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_leftovers(path)
    tmp = temp_name(path)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the umask applies, as for open()
    try:
        with contextlib.suppress(OSError):
            os.chmod(tmp, stat.S_IMODE(os.stat(path).st_mode))
        kwargs = {} if "b" in mode else {"encoding": encoding, "newline": newline}
        with os.fdopen(fd, mode, **kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def refuse_a_link(path: Path) -> None:
    """A folder is swapped by renaming: over a symbolic link that would replace the link, not what it points to
    (and a link loop cannot be looked into at all). Refused, with a clear :class:`InputError`."""
    if not os.path.islink(path):
        return
    try:
        os.stat(path)
    except OSError as e:
        why = "a symbolic link loop" if e.errno == errno.ELOOP else \
            f"a symbolic link to {os.readlink(path)!r}, which does not exist"
    else:
        why = f"a symbolic link (to {os.readlink(path)!r})"
    raise InputError(f"refusing to write the output here: it is {why}", file=str(path),
                     fix="choose a new output folder (-o), or pass the folder the link points to")


def _old(path: Path) -> Path:
    return path.with_name(f".{path.name}.old")


def recover_directory(path: str | os.PathLike) -> bool:
    """Undo a swap that was killed between its two renames (``path`` gone, its previous version beside it).

    Returns True when something was restored. Called before every swap and when a corpus is opened.
    """
    path = Path(path)
    old = _old(path)
    if not os.path.lexists(path) and old.is_dir():
        os.replace(old, path)
        _fsync_dir(path.parent)
        return True
    return False


def _remove_tree(path: Path) -> None:
    """Remove a folder of ours, making its read-only subfolders writable first where that is what stops it."""
    try:
        shutil.rmtree(path)
    except PermissionError:
        for folder, dirs, _ in os.walk(path):
            for d in [folder, *(os.path.join(folder, d) for d in dirs)]:
                with contextlib.suppress(OSError):
                    os.chmod(d, stat.S_IMODE(os.lstat(d).st_mode) | stat.S_IRWXU)
        shutil.rmtree(path)


def _set_aside(old: Path, path: Path) -> None:
    """Clear the way for a swap: a previous version left at ``.NAME.old`` (its removal failed last time) is
    removed, or, where it still cannot be, renamed to a temp name of ours that a later run removes."""
    try:
        _remove_tree(old)
    except OSError:
        os.replace(old, temp_name(path))


def _fsync_tree(folder: Path) -> None:
    for root, _, files in os.walk(folder):
        for name in files:
            p = os.path.join(root, name)
            if os.path.islink(p):
                continue
            with open(p, "rb") as fh:
                os.fsync(fh.fileno())


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike) -> Iterator[Path]:
    """Build a directory in a temp folder beside ``path``, then swap it in; on failure ``path`` is untouched.

    The swap is two renames (old aside, new in). A kill between them leaves the previous version at
    ``.NAME.old``; :func:`recover_directory` puts it back, and every reader and writer calls it first. The new
    folder gets the mode of the one it replaces. Once it is in place, nothing can make the write fail: a
    previous version that cannot be removed is left at ``.NAME.old`` with a warning, and removed next time.
    """
    path = Path(path)
    refuse_a_link(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    recover_directory(path)
    remove_leftovers(path)
    tmp = temp_name(path)
    os.mkdir(tmp, 0o777)  # the umask applies: a new folder gets what mkdir would give it
    try:
        yield tmp
        _fsync_tree(tmp)
        replaced = os.path.lexists(path)
        if replaced:
            os.chmod(tmp, stat.S_IMODE(os.stat(path).st_mode))
            old = _old(path)
            if os.path.lexists(old):
                _set_aside(old, path)
            os.replace(path, old)
            try:
                os.replace(tmp, path)
            except BaseException:
                os.replace(old, path)
                raise
        else:
            os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            _remove_tree(tmp)
        raise
    # the new version is in place: from here on a failure is a warning, never a failed write
    if replaced:
        try:
            _remove_tree(old)
        except OSError as e:
            log.warning(f"saved {path}, but its previous version could not be removed ({e.strerror or e}): it is "
                        f"left at {old}; the next save removes it, or remove it yourself")
    _fsync_dir(path.parent)
