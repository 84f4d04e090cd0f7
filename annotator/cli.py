"""``tage annotate``: the annotator's command (registered under the ``tage.commands`` entry points)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from tage_data.cli import msg
from tage_data.cli.app import app
from tage_data.cli.options import output_option
from tage_data.errors import TageError
from tage_data.extras import require


@app.command()
def annotate(
    corpus: Annotated[list[Path], typer.Argument(help="A canonical corpus folder or .jsonl file; or a release CSV folder / file (with --save-to). With --adjudicate: two or more annotators' copies of one queue.")],
    save_to: Annotated[Path | None, typer.Option("--save-to", help="Save into this canonical corpus folder instead of over CORPUS (needed for a release CSV).")] = None,
    annotator: Annotated[str | None, typer.Option("--annotator", help="Your annotator id, kept on every instruction you change (default: $USER).")] = None,
    keys: Annotated[Path | None, typer.Option("--keys", help="A TOML or JSON file of key overrides (default: ~/.config/tage/annotator-keys.toml).")] = None,
    adjudicate: Annotated[bool, typer.Option("--adjudicate", help="Merge the copies as `tage merge` does into -o OUT and adjudicate there: the disagreements first, each annotator's version side by side. Run again, it continues in OUT.")] = False,
    output: Annotated[Path | None, output_option("With --adjudicate: the merged corpus to write and annotate.")] = None,
    strategy: Annotated[str | None, typer.Option(help="With --adjudicate: what the merge proposes where the copies differ (agreed, majority, prefer=NAME; see tage merge).")] = None,
    names: Annotated[str | None, typer.Option(help="With --adjudicate: the copies' names, comma-separated (default: the annotator each queue was assigned to, else the folder name).")] = None,
    model: Annotated[Path | None, typer.Option("--model", help="A trained model folder: an opened instruction without suggestions gets this model's, made in the background (needs the model extra).")] = None,
) -> None:
    """Label instructions in a keyboard-first terminal UI. Every change is journaled before it shows, so a
    crash loses at most the keystroke in flight; q saves and quits."""
    from tage_data.text import comma_list

    _check_options(corpus, adjudicate, output, save_to, strategy, names)
    require("annotator", "tage annotate")
    from annotator.app import run, run_state
    from annotator.keys import load_keymap

    keymap = load_keymap(keys)
    suggester = None
    if model is not None:
        from annotator.suggester import Suggester, check_model_dir, model_suggest

        suggester = Suggester(model_suggest(check_model_dir(model)), name="/".join(model.resolve().parts[-2:]))
    if adjudicate:
        from annotator.adjudicate import open_adjudication

        opened, said = open_adjudication(corpus, output, strategy=strategy or "agreed", names=comma_list(names),
                                         annotator=annotator)
        msg.good(said)
        state = run_state(opened, keymap, suggester)
    else:
        state = run(corpus[0], save_to=save_to, annotator=annotator, keymap=keymap, suggester=suggester)
    if state.store.dirty:
        msg.warn(f"unsaved changes are kept in the journal {state.journal.path}; they come back when you reopen")
    elif state.last_save is None:
        msg.good(f"no changes: nothing written to {state.store.target}")
    else:
        msg.good(f"saved to {state.store.target}")


def _check_options(corpus: list[Path], adjudicate: bool, output: Path | None, save_to: Path | None,
                   strategy: str | None, names: str | None) -> None:
    example = "tage annotate --adjudicate queues/ana queues/ben -o merged"
    if adjudicate:
        if len(corpus) < 2:
            raise TageError("--adjudicate needs at least two annotators' copies", fix=example)
        if output is None:
            raise TageError("--adjudicate needs -o OUT: the folder the merged corpus is written to and adjudicated in",
                            fix=example)
        if save_to is not None:
            raise TageError("--adjudicate saves into -o OUT; --save-to does not apply", fix=example)
        return
    if len(corpus) > 1:
        raise TageError(f"{len(corpus)} corpora given: the annotator opens one, or adjudicates several copies "
                        "with --adjudicate", fix=example)
    if output is not None:
        raise TageError("-o is the merged corpus of --adjudicate", fix="to save into another folder, use --save-to OUT")
    if strategy is not None or names is not None:
        raise TageError("--strategy and --names go with --adjudicate", fix=example)
