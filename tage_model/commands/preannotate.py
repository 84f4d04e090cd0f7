"""``tage preannotate``: fill the suggestion layer of every todo instruction with a trained model's guesses."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from tage_data.cli import msg
from tage_data.cli.app import app
from tage_data.cli.options import Precision, output_option
from tage_data.extras import require


@app.command()
def preannotate(
    corpus: Annotated[Path, typer.Argument(help="The corpus (folder or .jsonl) whose todo instructions get suggestions.")],
    model: Annotated[Path, typer.Option("--model", "-m", help="A trained model folder (e.g. runs/tage/best).")],
    output: Annotated[Path, output_option("Corpus folder to write (replaced atomically; not CORPUS: inputs are only read).")],
    batch_size: Annotated[int, typer.Option(help="Instructions parsed together.", min=1)] = 64,
    # One thread a process: on a shared 2-core machine two threads in one process parsed 51-100 instructions/s,
    # one thread 264/s, two processes of one thread 324-403/s (docs/model.md). More cores: more processes.
    threads: Annotated[int, typer.Option(help="CPU threads per process (0: torch's default, one per core).", min=0)] = 1,
    precision: Annotated[Precision, typer.Option(help="Encoder precision (see tage predict).")] = Precision.auto,
    name: Annotated[str | None, typer.Option(help="The model's name in the layers (default: tage-model:RUN/FOLDER).")] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    report_file: Annotated[Path | None, typer.Option("--report", help="Also write the counts and the speed as JSON here.")] = None,
) -> None:
    """Suggest tasks, arguments and grounding chunks, with their scores, for every todo instruction (never for
    in_progress, done or needs_review ones). Instructions that already carry this model's suggestions are
    skipped, and a stopped run resumes. Runs under torchrun: each process takes a share, one write at the end."""
    require("model", "tage preannotate")
    from tage_model.preannotate import preannotate as run

    report = run(corpus, model, output, batch_size=batch_size, threads=threads, precision=precision.value,
                 name=name, progress=progress)
    if report is None:  # not rank 0: rank 0 reports
        return
    r = report
    if report_file is not None:
        import json

        from tage_data.atomic import atomic_write

        with atomic_write(report_file) as f:
            f.write(json.dumps(r.as_dict(), indent=2) + "\n")
    msg.good(f"{r.suggested} instructions suggested by {r.model.name} in {r.seconds:.1f} s "
             f"({r.per_second:.1f}/s, {r.processes} process{'es' if r.processes > 1 else ''}); written to {r.out}")
    msg.info(f"{r.instructions} instructions: {r.todo} todo ({r.already} already had these suggestions, "
             f"{r.resumed} from a stopped run, {r.empty} empty), {r.other_status} in progress, done or to review "
             f"(untouched)" + ("" if r.model.calibrated else "; the model is not calibrated: "
                               f"tage calibrate --model {model} --corpus DEV-CORPUS"))
