"""The distribution works outside the checkout: a wheel built from this tree, installed with the core
dependencies only into a fresh virtual environment, validates, lists, counts and scores; and every command
is listed even where its extra is missing (it says so when run)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
import venv
from pathlib import Path

import pytest

from conftest import HOUSEHOLD, REPO

SKIP = {".git", ".venv", "build", "dist", "demo-output", "runs", "__pycache__", ".pytest_cache", ".hypothesis"}


def test_every_package_folder_is_in_the_wheel_list():
    """pyproject.toml lists packages by hand (two of them are data folders outside tage_data/)."""
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(REPO).parts)
             for top in ("tage_data", "tage_model", "annotator") for p in (REPO / top).rglob("__init__.py")}
    assert found <= listed, f"add to [tool.setuptools] packages: {sorted(found - listed)}"


def test_tage_data_imports_nothing_above_it():
    """Neither the packages above it nor any optional extra, even after touching the lazy API."""
    code = ("import sys, tage_data, tage_data.cli, tage_data.plugins; tage_data.load; "
            "bad = [m for m in ('tage_model', 'annotator', 'torch', 'textual', 'spacy', 'datasets', 'pyarrow', "
            "'matplotlib') if m in sys.modules]; sys.exit(f'imported: {bad}' if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.fixture(scope="module")
def core_venv(tmp_path_factory) -> Path:
    """A fresh venv holding the built wheel and its core dependencies only (no extras)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(REPO, src, ignore=lambda d, names: [n for n in names if n in SKIP or n.endswith(".egg-info")])
    dist = tmp / "dist"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                        "-w", str(dist), str(src)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    (wheel,) = dist.glob("tage-*.whl")
    env_dir = tmp / "venv"
    venv.create(env_dir, with_pip=True)
    r = subprocess.run([str(env_dir / "bin" / "pip"), "install", "-q", str(wheel)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    return env_dir


def _tage(env_dir: Path, *args, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("TAGE_SCHEMAS", "TAGE_RECIPES", "PYTHONPATH")}
    return subprocess.run([str(env_dir / "bin" / "tage"), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


def test_the_wheel_works_outside_the_checkout(core_venv, tmp_path):
    work = tmp_path / "elsewhere"
    work.mkdir()
    corpus = shutil.copytree(HOUSEHOLD, work / "household")
    installed = subprocess.run([str(core_venv / "bin" / "python"), "-c",
                                "import tage_data, torch"], capture_output=True, text=True, cwd=work)
    assert installed.returncode != 0, "the core venv must not have torch"

    r = _tage(core_venv, "validate", corpus, cwd=work)
    assert r.returncode == 0, r.stdout + r.stderr
    r = _tage(core_venv, "inventory", "--kind", "task", cwd=work)
    assert r.returncode == 0 and "Picking" in r.stdout, r.stderr
    r = _tage(core_venv, "stats", corpus, "--json", cwd=work)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["splits"]["test"]["instructions"] == 67
    r = _tage(core_venv, "corpus", "list", cwd=work)
    assert r.returncode == 0 and "tage-release" in r.stdout and "huric" in r.stdout, r.stderr
    # the errata ship as data: the wheel's copy loads, and the opt-in checks run with the core alone
    r = subprocess.run([str(core_venv / "bin" / "python"), "-c", "from tage_data.errata import bundled_errata, "
                        "load_errata; print(len(load_errata(bundled_errata('tage-release')).entries))"],
                       capture_output=True, text=True, cwd=work)
    assert r.returncode == 0 and int(r.stdout) > 0, r.stderr
    r = _tage(core_venv, "validate", corpus, "--grounding-names", cwd=work)
    assert r.returncode == 0, r.stdout + r.stderr

    # the scorer needs no model package: gold against itself is a perfect score
    r = _tage(core_venv, "evaluate", "--gold", corpus, "--pred", corpus / "test.jsonl", "--split", "test",
              "--json", cwd=work)
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["f1"] == pytest.approx(1.0) and report["f1_grounded"] == pytest.approx(1.0)

    # every command is listed with the core alone; one whose extra is missing says which, exit 2
    r = _tage(core_venv, "--help", cwd=work)
    assert r.returncode == 0 and "could not be loaded" not in r.stderr, r.stderr
    for command in ("validate", "evaluate", "train", "predict", "annotate", "ground", "split", "stats"):
        assert command in r.stdout
    for args, extra in ((("train",), "model"), (("predict", "go to the door"), "model"),
                        (("annotate", corpus), "annotator"), (("import", "alfred", work, "-o", work / "q"), "nlp")):
        r = _tage(core_venv, *args, cwd=work)
        assert r.returncode == 2, (args, r.stdout, r.stderr)
        assert f"pip install 'tage[{extra}]'" in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)
    assert not (work / "q").exists()


def test_python_dash_m_runs_the_cli():
    """torchrun needs a module to run: `python -m tage_data` is the `tage` command."""
    r = subprocess.run([sys.executable, "-m", "tage_data", "inventory", "--kind", "modifier"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "isColour" in r.stdout, r.stderr
