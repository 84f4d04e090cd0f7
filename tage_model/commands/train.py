"""``tage train``: train the tagE model (or the baseline) from a config file plus dotted overrides."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from tage_data.cli import msg
from tage_data.cli.app import app
from tage_data.extras import require


@app.command(context_settings={"allow_extra_args": True})
def train(
    overrides: Annotated[list[str] | None, typer.Argument(help="Config overrides: section.key=value (e.g. train.corpus=DIR train.lr=3e-4).")] = None,
    config: Annotated[Path | None, typer.Option("--config", "-c", help="TOML or JSON config (see tage_model/configs/).")] = None,
) -> None:
    """Train; resumes from <train.out>/last when it exists. Runs unchanged under torchrun (DDP)."""
    require("model", "tage train")
    from tage_model.config import load_config
    from tage_model.train import train as run

    cfg = load_config(config, overrides or [])
    result = run(cfg)
    if result.model is not None and result.model_dev:
        d = result.model_dev
        which = (f"mean of the last {cfg.train.average_last} epochs" if result.model.name == "averaged"
                 else f"best dev epoch {result.best_epoch}")
        dev = ("dev was trained on, so its F1 is not a held-out figure" if cfg.train.learns_dev
               else f"dev F1 {d['f1']:.4f}, with grounding {d['f1_grounded']:.4f}")
        msg.good(f"model in {result.model} ({which}): {dev}")
