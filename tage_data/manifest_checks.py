"""The validator's reading of a corpus folder's ``manifest.json``: which member files to read, and every way the
manifest and the folder disagree, as findings.

A manifest is input like any other: an entry may name ``../../etc/passwd``, an absolute path, or a member that is
a symbolic link out of the folder. Such an entry is a finding (TG709) and is never opened, so nothing outside the
folder is read or quoted. A member that is missing, listed twice, or holds another number of instructions than the
manifest says, and a ``.jsonl`` file of instructions that the manifest does not list (readers skip it), are TG705;
a member edited since the manifest was written is TG707.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import ValidationError

from .corpus import MANIFEST, CorpusFile, Manifest, _first_error, member_problem, sha256_file
from .findings import Finding
from .jsonfile import BOM, line_of, load_json
from .model import Instruction
from .names import RULE, name_problem

_RESAVE = "re-save the corpus with tage (tage import, tage split, the annotator), or correct manifest.json"


@dataclass(frozen=True)
class Member:
    """A member file the manifest lists, safe to read."""

    path: Path
    entry: CorpusFile
    manifest: Path
    manifest_line: int  # where manifest.json lists it

    def count_finding(self, found: int) -> Finding | None:
        """TG705 when the file holds another number of instructions than the manifest says."""
        if found == self.entry.instructions:
            return None
        return Finding(str(self.manifest), self.manifest_line, "TG705",
                       f"the manifest says {self.entry.path} holds {self.entry.instructions} instructions; it holds "
                       f"{found}", text=self.entry.path, fix=_RESAVE)


@dataclass
class ManifestCheck:
    folder: Path
    members: list[Member] = field(default_factory=list)
    findings: list[Finding] = field(default_factory=list)

    @property
    def manifest(self) -> Path:
        return self.folder / MANIFEST


def _inside(path: Path, folder: Path) -> bool:
    """Whether ``path``, symbolic links followed, lies in ``folder`` (realpath never raises on a link loop)."""
    root = os.path.realpath(folder)
    return os.path.realpath(path).startswith(root + os.sep)


def check_manifest(folder: Path) -> ManifestCheck:
    """The members of ``folder`` to read and the manifest's findings. A manifest that is not JSON at all is an
    :class:`~tage_data.errors.InputError` (the folder cannot be validated); anything else is a finding."""
    out = ManifestCheck(Path(folder))
    manifest = out.manifest
    data = load_json(manifest, what="manifest")
    raw = manifest.read_bytes()
    text = raw.decode("utf-8", errors="replace")
    mfile = str(manifest)

    def finding(line: int | None, code: str, message: str, fix: str | None = _RESAVE, excerpt: str = "") -> None:
        out.findings.append(Finding(mfile, line or 1, code, message, text=excerpt, fix=fix))

    if raw.startswith(BOM):
        finding(1, "TG706", "file starts with a UTF-8 byte-order mark (ignored)", "save the file as UTF-8 without BOM")
    if not isinstance(data, dict):
        finding(1, "TG705", "the manifest is not a JSON object")
        return out
    entries = data.get("files", [])
    try:
        Manifest.model_validate({**data, "files": []})
    except ValidationError as e:
        finding(1, "TG705", f"invalid manifest: {_first_error(e)}")
    if not isinstance(entries, list):
        finding(line_of(text, "files"), "TG705", "the manifest's 'files' is not a list")
        return out
    listed: set[str] = set()
    for i, entry in enumerate(entries, 1):
        name = entry.get("path") if isinstance(entry, dict) else None
        line = line_of(text, name) if isinstance(name, str) else None
        problem = member_problem(out.folder, name) if isinstance(name, str) else None
        if problem is not None:  # the readers' own rule (corpus.member_problem), so the two never disagree
            finding(line, "TG709", f"file entry {i} {name!r} cannot be a file of this folder: {problem}; it is "
                    "not read", f"list the corpus's own files by relative paths of plain names: {RULE}", name[:80])
            continue
        split = entry.get("split") if isinstance(entry, dict) else None
        if isinstance(split, str) and name_problem(split) is not None:
            finding(line, "TG709", f"file entry {i}: split name {split!r} cannot be a file name: "
                    f"{name_problem(split)}", f"use {RULE}", split[:80])
        try:
            member = CorpusFile.model_validate(entry)
        except ValidationError as e:
            finding(line, "TG705", f"file entry {i} is invalid: {_first_error(e)}")
            continue
        if member.path in listed:
            finding(line_of(text, name, 2) or line, "TG705", f"{member.path} is listed twice; it is read once")
            continue
        listed.add(member.path)
        path = out.folder / member.path
        if not os.path.lexists(path):
            finding(line, "TG705", f"listed file {member.path} is missing")
        elif not path.is_file():
            finding(line, "TG705", f"listed file {member.path} is not a regular file")
        else:
            out.members.append(Member(path, member, manifest, line or 1))
    out.findings += _unlisted(out.folder, listed)
    return out


def edited_finding(member: Member) -> Finding | None:
    """TG707 when the member's sha256 differs from the manifest's."""
    try:
        if sha256_file(member.path) == member.entry.sha256:
            return None
    except OSError:
        return None  # unreadable: reading its lines says so, with the reason
    return Finding(str(member.path), 1, "TG707", "sha256 differs from the manifest's",
                   fix="the file was edited outside tage: re-save it with tage, or re-import")


def _unlisted(folder: Path, listed: set[str]) -> Iterator[Finding]:
    """TG705 for each ``.jsonl`` file of the folder, not in the manifest, whose first line is an instruction
    (reports such as repairs.jsonl or grounding-report.jsonl are not)."""
    for path in sorted(folder.glob("*.jsonl")):
        if path.name in listed or not _inside(path, folder) or not path.is_file():
            continue
        try:
            with open(path, "rb") as fh:
                head = fh.read(1 << 20)  # enough for a first line of instructions; a longer one is no instruction file
        except OSError:
            continue
        first = next((line for line in head.removeprefix(BOM).splitlines() if line.strip()), b"")
        try:
            Instruction.model_validate_json(first)
        except ValidationError:
            continue
        yield Finding(str(path), 1, "TG705", f"{path.name} holds instructions but the manifest does not list it: "
                      "readers of the corpus skip it", fix=_RESAVE)
