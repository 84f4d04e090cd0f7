"""Declarative corpus recipes (``corpora/recipes/*.json``): files, checksums, license, citation, upstream.

``fetch`` takes every file from a local copy (``source``) or downloads it, verifies its sha256 either way,
and writes it atomically; nothing unverified is ever left at the destination.
"""

from __future__ import annotations

import hashlib
import os
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

from .atomic import atomic_write
from .errors import InputError
from .jsonfile import load_json
from .resources import recipes_dir



@dataclass(frozen=True)
class RecipeFile:
    path: str
    sha256: str
    url: str | None = None
    bytes: int | None = None


@dataclass(frozen=True)
class Recipe:
    name: str
    description: str
    license: str
    citation: str
    homepage: str
    files: tuple[RecipeFile, ...]
    upstream: str = ""
    importer: str = ""
    reference_statistics: dict = field(default_factory=dict)


def recipe_paths() -> list[Path]:
    return sorted(recipes_dir().glob("*.json"))


def load_recipe(name: str) -> Recipe:
    for p in recipe_paths():
        if p.stem == name:
            d = load_json(p, what="recipe")
            files = tuple(RecipeFile(f["path"], f["sha256"], f.get("url"), f.get("bytes")) for f in d["files"])
            return Recipe(d["name"], d.get("description", ""), d.get("license", ""), d.get("citation", ""),
                          d.get("homepage", ""), files, d.get("upstream", ""), d.get("importer", ""),
                          d.get("reference_statistics", {}))
    known = ", ".join(p.stem for p in recipe_paths())
    raise InputError(f"no recipe named {name!r}", fix=f"known corpora: {known}")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@dataclass
class VerifyResult:
    ok: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    mismatched: list[str] = field(default_factory=list)

    @property
    def clean(self) -> bool:
        return not self.missing and not self.mismatched


def verify(recipe: Recipe, folder: Path) -> VerifyResult:
    result = VerifyResult()
    for f in recipe.files:
        p = Path(folder) / f.path
        if not p.is_file():
            result.missing.append(f.path)
        elif _sha256(p.read_bytes()) != f.sha256:
            result.mismatched.append(f.path)
        else:
            result.ok.append(f.path)
    return result


def _download(url: str, timeout: float = 60) -> bytes:
    try:
        with urllib.request.urlopen(url, timeout=timeout) as r:  # noqa: S310 (https URLs from our recipes)
            return r.read()
    except OSError as e:
        raise InputError(f"download failed: {e}", where=url,
                         fix="check the network, or fetch from a local copy with --from DIR") from None


def fetch(recipe: Recipe, dest: Path, source: Path | None = None) -> int:
    """Copy or download every file into ``dest``, verifying sha256 first. Returns files written."""
    # Verify everything before writing anything, so a bad copy leaves ``dest`` as it was.
    blobs: list[tuple[RecipeFile, bytes]] = []
    for f in recipe.files:
        if source is not None:
            p = Path(source) / f.path
            if not p.is_file():
                raise InputError(f"file {f.path} of {recipe.name} is missing from the local copy", file=str(p),
                                 fix="point --from at the corpus folder itself")
            data = p.read_bytes()
        else:
            if not f.url:
                raise InputError(f"recipe gives no address for {f.path}", fix="use --from DIR with a local copy")
            data = _download(f.url)
        if _sha256(data) != f.sha256:
            raise InputError(f"sha256 of {f.path} does not match the recipe", file=str(source / f.path) if source else f.url,
                             fix="the copy is corrupt or a different version; get the upstream revision named in the recipe")
        blobs.append((f, data))
    for f, data in blobs:
        with atomic_write(Path(dest) / f.path, "wb") as out:
            out.write(data)
    return len(blobs)


def default_destination(name: str) -> Path:
    root = os.environ.get("TAGE_DATA") or Path.home() / ".cache" / "tage" / "corpora"
    return Path(root) / name
