"""The README's main job runs end to end on the bundled corpus (slow: it trains a model for two minutes)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_demo_script_runs(tmp_path):
    tage = Path(sys.executable).with_name("tage")
    env = {**os.environ, "TAGE": str(tage)}
    r = subprocess.run(["bash", str(ROOT / "scripts" / "demo.sh")], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "Picking" in r.stdout and (ROOT / "demo-output" / "model" / "best").is_dir()
