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


def _commands():
    """Every registered command as (its name, its click command), sub-commands included."""
    import typer

    from tage_data.cli.app import app
    from tage_data.plugins import load_commands

    load_commands()
    stack = [("tage", typer.main.get_command(app))]
    while stack:
        name, cmd = stack.pop()
        if hasattr(cmd, "commands"):  # a group (typer's own click types, so no isinstance on click's)
            stack += [(f"{name} {n}", c) for n, c in cmd.commands.items()]
        else:
            yield name, cmd


def test_every_vocabulary_option_is_spelled_the_same():
    """The README promises one option name: `--vocabulary`, with `--vocab` as its short alias, everywhere."""
    found = {name: p.opts for name, cmd in _commands() for p in cmd.params if "vocab" in p.name}
    assert found, "no command has a vocabulary option"
    wrong = {name: opts for name, opts in found.items() if sorted(opts) != ["--vocab", "--vocabulary"]}
    assert not wrong, f"use tage_data.cli.options.vocabulary_option() in: {wrong}"
