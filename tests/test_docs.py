"""The README's promises that can drift: the code table and the two set-up commands."""

import re
from pathlib import Path

from tage_data.findings import CODES

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def test_readme_lists_every_finding_code_with_its_severity():
    table = dict(re.findall(r"^\| (TG\d{3}) \| (error|warning) \|", README, flags=re.M))
    assert table == {code: severity for code, (severity, _) in CODES.items()}


def test_readme_gives_the_two_setup_commands():
    assert "make demo" in README and "make test" in README
    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    assert re.search(r"^demo:", makefile, re.M) and re.search(r"^test:", makefile, re.M)
