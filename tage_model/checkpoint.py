"""A trained model folder — no pickle anywhere:

    model.safetensors      all weights (encoder included)
    config.json            the resolved run configuration (tage_model.config.Config)
    inventories.json       label lists used (task / argument types with EOS, grounding tags, vocabulary)
                           and the sha256 of the inventory files they came from
    encoder/               the encoder's architecture (config.json) and its tokenizer files
    metrics.json           dev scores of this checkpoint
    lexicon.json           the class names the grounding head reads (only with model.lexicon = true)
"""

from __future__ import annotations

import json
from pathlib import Path

from tage_data.atomic import atomic_directory, atomic_write
from tage_data.corpus import inventory_hashes
from tage_data.errors import InputError

from .config import Config
from .data import Labels
from .lexicon import LEXICON_FILE, ClassLexicon

WEIGHTS = "model.safetensors"


def build_model(cfg: Config, bert, labels: Labels, lexicon=None):
    """The model of ``cfg``. ``lexicon``: its :class:`~tage_model.lexicon.ClassLexicon` when ``model.lexicon`` is
    set (a loaded model's own; None: built from the installed vocabularies, for a new run)."""
    if cfg.model.kind == "tage":
        from .model import TagE
        if cfg.model.lexicon and lexicon is None:
            lexicon = ClassLexicon.of(labels.vocabulary)
        return TagE(cfg.model, bert, labels, lexicon if cfg.model.lexicon else None)
    if cfg.model.lexicon:
        raise InputError("model.lexicon is a setting of the tagE model, not of the baseline",
                         fix="leave model.lexicon out with model.kind=bio")
    if cfg.model.kind == "bio":
        from .baseline import BioTagger
        return BioTagger(cfg.model, bert, labels)
    raise InputError(f"unknown model.kind {cfg.model.kind!r}", fix="use model.kind=tage or model.kind=bio")


def save_model(folder: Path, model, cfg: Config, labels: Labels, tokenizer, metrics: dict | None = None,
               extra=None) -> None:
    """Write the model folder atomically (a crash never leaves half a checkpoint over a good one)."""
    from safetensors.torch import save_file

    with atomic_directory(folder) as tmp:
        state = {k: v.detach().contiguous().cpu() for k, v in model.state_dict().items()}
        save_file(state, str(tmp / "model.safetensors"), metadata={"format": "pt", "kind": cfg.model.kind})
        (tmp / "config.json").write_text(cfg.to_json(), encoding="utf-8")
        inv = json.loads(labels.to_json())
        inv["inventory_sha256"] = inventory_hashes()
        (tmp / "inventories.json").write_text(json.dumps(inv, indent=2) + "\n", encoding="utf-8")
        enc = tmp / "encoder"
        enc.mkdir()
        model.encoder.bert.config.to_json_file(str(enc / "config.json"))
        tokenizer.save_pretrained(str(enc))
        (tmp / "metrics.json").write_text(json.dumps(metrics or {}, indent=2) + "\n", encoding="utf-8")
        if getattr(model, "lexicon", None) is not None:
            (tmp / LEXICON_FILE).write_text(model.lexicon.to_json(), encoding="utf-8")
        if extra is not None:
            extra(tmp)  # more files that must appear together with the weights (training state)


def load_model(folder: Path | str):
    """(model in eval mode, tokenizer, config, labels) from a model folder."""
    from transformers import AutoTokenizer

    from .encoders import encoder_from_config

    folder = Path(folder)
    _check_folder(folder)
    cfg = saved_config(folder / "config.json")
    labels = Labels.from_file(folder / "inventories.json")
    tokenizer = AutoTokenizer.from_pretrained(str(folder / "encoder"), use_fast=True)
    bert = encoder_from_config(json.loads((folder / "encoder" / "config.json").read_text(encoding="utf-8")))
    model = build_model(cfg, bert, labels, saved_lexicon(folder, labels) if cfg.model.lexicon else None)
    model.load_state_dict(_fitting_weights(model, folder, "train the model again with this version of tage "
                                                          "(the layout of the decoders changed)"), strict=True)
    model.eval()
    return model, tokenizer, cfg, labels


def saved_lexicon(folder: Path, labels: Labels):
    """The class names a model trained with ``model.lexicon`` reads (its ``lexicon.json``)."""
    lexicon = ClassLexicon.from_file(folder / LEXICON_FILE)
    classes = {t[2:] for t in labels.tags if t != "O"}
    stray = sorted({c for names in lexicon.phrases.values() for c in names} - classes)
    if lexicon.vocabulary != labels.vocabulary or stray:
        raise InputError(f"the lexicon is not of the model's vocabulary {labels.vocabulary}"
                         + (f" (classes {', '.join(stray[:3])} are not its)" if stray else
                            f" but of {lexicon.vocabulary}"),
                         file=str(folder / LEXICON_FILE), fix="copy the whole model folder `tage train` wrote")
    return lexicon


def saved_config(path: Path) -> Config:
    """The config a model folder was trained with. Its ``train`` keys say how it was trained and do not change
    how it parses, so keys this version does not know (from a newer tage) are dropped rather than refused; an
    unknown ``encoder`` or ``model`` key still is, as the model could not be rebuilt without it."""
    import dataclasses

    from .config import TrainConfig

    data = json.loads(path.read_text(encoding="utf-8"))
    known = {f.name for f in dataclasses.fields(TrainConfig)}
    if isinstance(data.get("train"), dict):
        data["train"] = {k: v for k, v in data["train"].items() if k in known}
    return Config.from_dict(data, str(path))


def _check_folder(folder: Path) -> None:
    for name in (WEIGHTS, "config.json", "inventories.json", "encoder/config.json"):
        if not (folder / name).exists():
            raise InputError(f"not a tagE model folder: {name} is missing", file=str(folder),
                             fix="point at a model folder `tage train` wrote (its averaged/ or best/)")


def _fitting_weights(model, folder: Path, fix: str) -> dict:
    """The weights of ``folder``, when they fit ``model`` key for key and shape for shape."""
    from safetensors.torch import load_file

    weights = load_file(str(folder / WEIGHTS))
    expected = model.state_dict()
    missing = sorted(expected.keys() - weights.keys())
    unexpected = sorted(weights.keys() - expected.keys())
    wrong = sorted(k for k in expected.keys() & weights.keys() if expected[k].shape != weights[k].shape)
    if missing or unexpected or wrong:
        def some(names):
            return ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
        parts = [f"{what}: {some(names)}" for what, names in
                 (("missing", missing), ("not in this model", unexpected), ("of another shape", wrong)) if names]
        raise InputError("the saved weights do not fit this version's model (" + "; ".join(parts) + ")",
                         file=str(folder / WEIGHTS), fix=fix)
    return weights


# The settings that make the weights of two runs interchangeable (layer sizes, what the encoder is, how words
# are read from it); the others (dropout, decoding limits, max_subwords, everything in [train]) may differ.
ARCHITECTURE = {"encoder": ("name", "pooling", "tiny_hidden", "tiny_layers"),
                "model": ("kind", "hidden", "type_dim", "attention", "grounding_feeds_arguments", "lexicon")}


def init_from(model, folder: Path | str, cfg: Config, labels: Labels) -> None:
    """Load the weights of the model folder ``folder`` into ``model`` (a new run of ``cfg``, labels ``labels``):
    the label inventories and the architecture must be the same, else one clear error saying what differs."""
    folder = Path(folder)
    where = "train.init_from"
    if not folder.is_dir():
        raise InputError("no such model folder", file=str(folder),
                         fix=f"set {where} to a model folder `tage train` wrote (its averaged/ or best/)")
    _check_folder(folder)
    theirs = Labels.from_file(folder / "inventories.json")
    diffs = []
    for what, a, b in (("task types", theirs.task_types, labels.task_types),
                       ("argument types", theirs.argument_types, labels.argument_types),
                       ("grounding tags", theirs.tags, labels.tags)):
        if a != b:
            only_theirs, only_ours = sorted(set(a) - set(b)), sorted(set(b) - set(a))
            detail = "; ".join(x for x in (f"only the model's: {', '.join(only_theirs[:5])}" if only_theirs else "",
                                           f"only this run's: {', '.join(only_ours[:5])}" if only_ours else "") if x)
            diffs.append(f"{what} differ ({detail or 'same names, another order'})")
    if theirs.vocabulary != labels.vocabulary:
        diffs.insert(0, f"vocabulary {theirs.vocabulary} (the model) vs {labels.vocabulary} (this run)")
    if diffs:
        raise InputError("the label inventories of the model differ from this run's: " + "; ".join(diffs),
                         file=str(folder / "inventories.json"),
                         fix="train with the inventories and train.vocabulary the model was trained with, or start "
                             "from scratch (no train.init_from)")
    saved = json.loads((folder / "config.json").read_text(encoding="utf-8"))
    ours = cfg.to_dict()
    changed = [f"{section}.{key}={saved.get(section, {}).get(key)!r} (this run: {ours[section][key]!r})"
               for section, keys in ARCHITECTURE.items() for key in keys
               if saved.get(section, {}).get(key) != ours[section][key]]
    if changed:
        raise InputError("the model's architecture differs from this run's: " + ", ".join(changed),
                         file=str(folder / "config.json"),
                         fix="give this run the model's settings (e.g. the same --config), or no train.init_from")
    model.load_state_dict(_fitting_weights(model, folder, "train.init_from needs a model of this version of tage"))


def weights_sha256(folder: Path | str) -> str:
    """The sha256 of a model folder's weights file: what names the model in the suggestions it makes."""
    from tage_data.corpus import sha256_file

    return sha256_file(Path(folder) / WEIGHTS)


def write_json(path: Path, data: dict) -> None:
    with atomic_write(path) as f:
        f.write(json.dumps(data, indent=2) + "\n")
