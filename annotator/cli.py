"""``tage annotate``: the annotator's command (registered under the ``tage.commands`` entry points)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from tage_data.cli import msg
from tage_data.cli.app import app
from tage_data.extras import require


@app.command()
def annotate(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file; or a release CSV folder / file (with --save-to).")],
    save_to: Annotated[Path | None, typer.Option("--save-to", help="Save into this canonical corpus folder instead of over CORPUS (needed for a release CSV).")] = None,
    annotator: Annotated[str | None, typer.Option("--annotator", help="Your annotator id, kept on every instruction you change (default: $USER).")] = None,
    keys: Annotated[Path | None, typer.Option("--keys", help="A TOML or JSON file of key overrides (default: ~/.config/tage/annotator-keys.toml).")] = None,
) -> None:
    """Label instructions in a keyboard-first terminal UI. Every change is journaled before it shows, so a
    crash loses at most the keystroke in flight; q saves and quits."""
    require("annotator", "tage annotate")
    from annotator.app import run
    from annotator.keys import load_keymap

    state = run(corpus, save_to=save_to, annotator=annotator, keymap=load_keymap(keys))
    if state.store.dirty:
        msg.warn(f"unsaved changes are kept in the journal {state.journal.path}; they come back when you reopen")
    elif state.last_save is None:
        msg.good(f"no changes: nothing written to {state.store.target}")
    else:
        msg.good(f"saved to {state.store.target}")
