"""The README's main job runs end to end on the bundled corpus (slow: it trains a model for two minutes), into the
folder it is given; it never touches the checkout's demo-output/ then, and never empties a folder it did not write."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "scripts" / "demo.sh"


def _demo(*args: str, cwd: Path = ROOT, timeout: int = 900, **env: str) -> subprocess.CompletedProcess:
    tage = Path(sys.executable).with_name("tage")
    return subprocess.run(["bash", str(DEMO), *args], cwd=cwd, env={**os.environ, "TAGE": str(tage), **env},
                          capture_output=True, text=True, timeout=timeout)


def _stamp(folder: Path):
    """What would show that the demo wrote into (or emptied) ``folder``."""
    return folder.stat().st_mtime_ns if folder.exists() else None


@pytest.mark.slow
def test_demo_script_runs(tmp_path):
    before = _stamp(ROOT / "demo-output")
    out = tmp_path / "demo"
    r = _demo(str(out))
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "Picking" in r.stdout and (out / "model" / "averaged").is_dir() and (out / "evaluation.json").is_file()
    assert "LOAD REPORT" not in r.stdout + r.stderr  # loading the encoder says nothing a user must act on
    assert _stamp(ROOT / "demo-output") == before


def test_demo_refuses_to_empty_a_folder_it_did_not_write(tmp_path):
    keep = tmp_path / "mine" / "notes.txt"
    keep.parent.mkdir()
    keep.write_text("not the demo's", encoding="utf-8")
    for r in (_demo(str(keep.parent), timeout=60), _demo(timeout=60, TAGE_DEMO_OUT=str(keep.parent)),
              _demo("mine", cwd=tmp_path, timeout=60)):  # a relative folder is the caller's, not the checkout's
        assert r.returncode == 2 and "is not a folder this demo wrote" in r.stderr, r.stderr
        assert keep.read_text(encoding="utf-8") == "not the demo's"
