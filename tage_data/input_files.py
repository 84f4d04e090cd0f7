"""What tagE reads: regular files within stated size limits, each with one clear message for anything else.

A path given to a command may be missing, a symbolic link loop, a device (``/dev/zero`` never ends), a pipe or
a folder where a file was meant; a file may be larger than anything of its kind. Each reader asks here first,
so that none of these grows memory without bound or ends in a traceback. The limits are stated once, here, and
in docs/safe-io.md:

* a line of a JSON Lines or CSV file: :data:`MAX_LINE_BYTES` (16 MiB; a canonical instruction is well under
  1 KiB, ALFRED's longest annotations line about 40 KiB);
* a file read whole (a HuRIC ``.hrc``, a release CSV): the limit its reader states, e.g.
  :data:`tage_data.converters.huric_xml.MAX_HRC_BYTES`.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from .errors import InputError

MiB = 1 << 20
MAX_LINE_BYTES = 16 * MiB


def path_problem(path: Path) -> str | None:
    """Why ``path`` cannot be read at all (missing, a symbolic link loop or a dangling link), or None."""
    try:
        os.stat(path)
    except FileNotFoundError:
        return "it is a symbolic link to something that does not exist" if os.path.islink(path) \
            else "no such file or folder"
    except OSError as e:
        if e.errno == errno.ELOOP:
            return "it is a symbolic link loop"
        return f"cannot be read: {e.strerror or e}"
    return None


def check_path(path: Path | str, fix: str | None = None) -> Path:
    """``path`` when it exists (after following links); a clear :class:`InputError` otherwise."""
    path = Path(path)
    if (why := path_problem(path)) is not None:
        raise InputError(why, file=str(path), fix=fix)
    return path


def regular_file(path: Path | str, what: str = "file", *, max_bytes: int | None = None) -> int:
    """The size of ``path`` when it is a regular file of at most ``max_bytes``; a clear :class:`InputError`
    for anything else (missing, a link loop, a folder, a device such as /dev/zero, a pipe, too large)."""
    path = check_path(path)
    st = os.stat(path)
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"the {what} is a folder, not a file", file=str(path), fix=f"pass the {what} itself")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a pipe" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode) else "special")
        raise InputError(f"the {what} is not a regular file (it is {kind}, which may never end)", file=str(path),
                         fix="save the data to a file first, and pass that file")
    if max_bytes is not None and st.st_size > max_bytes:
        raise InputError(f"the {what} is {_size(st.st_size)}, past the limit of {_size(max_bytes)} for a {what}",
                         file=str(path), fix="is this the right file? (the limits: docs/safe-io.md)")
    return st.st_size


def read_bytes(path: Path | str, what: str = "file", *, max_bytes: int) -> bytes:
    """The content of a regular file of at most ``max_bytes``, or a clear :class:`InputError`."""
    regular_file(path, what, max_bytes=max_bytes)
    try:
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as e:
        raise InputError(f"cannot read the {what}: {e.strerror or e}", file=str(path)) from None
    if len(data) > max_bytes:  # it grew since it was measured
        raise InputError(f"the {what} is past the limit of {_size(max_bytes)} for a {what}", file=str(path))
    return data


def line_too_long(path: Path | str, lineno: int, limit: int = MAX_LINE_BYTES) -> InputError:
    return InputError(f"line longer than {_size(limit)}, the limit for one line", file=str(path), line=lineno,
                      fix="one line holds one record; is this the right file?")


def _size(n: int) -> str:
    return f"{n / MiB:.3g} MiB" if n >= MiB else f"{n:,} bytes"
