"""Every command that needs an optional extra, run with that extra hidden: one message naming the extra and
the pip command, exit 2, no traceback, nothing written."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import HOUSEHOLD, REPO

ALFRED = REPO / "tests" / "fixtures" / "alfred" / "annotations.jsonl"

# The modules each extra brings; hiding them makes `import` fail as on a machine without the extra.
HIDDEN = {
    "nlp": ["spacy"],
    "hf": ["datasets"],
    "hub": ["pyarrow"],
    "plot": ["matplotlib"],
    "model": ["torch", "transformers", "safetensors"],
    "annotator": ["textual"],
}


def _cases(tmp):
    gold, pred = HOUSEHOLD, HOUSEHOLD / "test.jsonl"
    return [
        ("nlp", ["import", "alfred", ALFRED, "-o", tmp / "out"]),
        ("nlp", ["ground", HOUSEHOLD, "--vocabulary", "alfred-objects", "-o", tmp / "out"]),
        ("nlp", ["export", "spacy", HOUSEHOLD, "-o", tmp / "out"]),
        ("nlp", ["import", "spacy", tmp, "-o", tmp / "out"]),
        ("hf", ["export", "hf-datasets", HOUSEHOLD, "-o", tmp / "out"]),
        ("hf", ["import", "hf-datasets", tmp, "-o", tmp / "out"]),
        ("hub", ["export", "hf-hub", HOUSEHOLD, "-o", tmp / "out"]),
        ("hub", ["import", "hf-hub", tmp, "-o", tmp / "out"]),
        ("plot", ["split", HOUSEHOLD, "-o", tmp / "out", "--plot", tmp / "out.png"]),
        ("plot", ["evaluate", "--gold", gold, "--pred", pred, "--confusion-png", tmp / "out.png"]),
        ("model", ["train", "train.corpus=" + str(HOUSEHOLD), "train.out=" + str(tmp / "out")]),
        ("model", ["predict", "-m", tmp, "go to the door"]),
        ("model", ["evaluate", "--gold", gold, "--model", tmp]),
        ("annotator", ["annotate", HOUSEHOLD, "--save-to", tmp / "out"]),
    ]


CASES = [(extra, i) for i, (extra, _) in enumerate(_cases(REPO))]


@pytest.mark.parametrize("extra,index", CASES, ids=[f"{e}-{' '.join(map(str, _cases(REPO)[i][1][:2]))}" for e, i in CASES])
def test_a_missing_extra_is_one_clear_message(tmp_path, extra, index):
    _, args = _cases(tmp_path)[index]
    hide = "".join(f"sys.modules[{m!r}] = None; " for m in HIDDEN[extra])
    code = f"import sys; {hide}sys.argv = ['tage'] + sys.argv[1:]; from tage_data.cli import main; main()"
    r = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert f"pip install 'tage[{extra}]'" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.png").exists()
