"""`tage train` under torchrun: two CPU processes with gloo train a few steps and write one checkpoint."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")
pytest.importorskip("transformers")

from tage_data.corpus import write_corpus  # noqa: E402
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Task  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _ins(i: int, split: str) -> Instruction:
    tokens = ("pick", "up", "the", "cup") if i % 2 else ("go", "to", "the", "kitchen")
    task = Task(span=Span(start=0, end=1 if i % 2 else 0), type="Picking" if i % 2 else "Motion",
                arguments=(Argument(span=Span(start=3, end=3), type="Theme" if i % 2 else "Goal"),))
    tags = ("O", "O", "O", "B-cup" if i % 2 else "B-kitchen")
    return Instruction(id=f"ddp/{split}/{i}", text=" ".join(tokens), tokens=tokens, tasks=(task,), split=split,
                       grounding=(GroundingLayer(vocabulary="tage-release@1", tags=tags),))


@pytest.mark.slow
def test_two_cpu_processes_with_gloo(tmp_path):
    torchrun = shutil.which("torchrun", path=str(Path(sys.executable).parent)) or shutil.which("torchrun")
    if torchrun is None:
        pytest.skip("torchrun not found")
    write_corpus(tmp_path / "corpus", [*(_ins(i, "train") for i in range(12)), *(_ins(i, "dev") for i in range(2))],
                 name="ddp")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    cmd = [torchrun, "--standalone", "--nproc_per_node=2", "-m", "tage_data.cli", "train",
           "encoder.name=tiny", "model.hidden=32", "model.attention=16", f"train.corpus={tmp_path / 'corpus'}",
           f"train.out={tmp_path / 'run'}", "train.batch_size=2", "train.max_steps=4", "train.progress=false"]
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    state = json.loads((tmp_path / "run" / "last" / "trainer.json").read_text())
    assert state["step"] == 4  # 4 global steps of 2 processes x 2 instructions: 16 instructions seen
    assert (tmp_path / "run" / "best" / "model.safetensors").exists()
    assert res.stderr.count("stopped (max_steps)") == 1  # only rank 0 reports
