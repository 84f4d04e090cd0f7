"""The one training loop: AdamW, early stopping on dev, deterministic, resumable, DDP-ready.

    tage train --config tage_model/configs/tage.toml train.corpus=/tmp/release train.out=runs/a

Layout of ``train.out``::

    config.json   the resolved configuration          best/      the best model on dev (a model folder)
    history.json  loss, rates, dev scores per epoch   averaged/  the mean of the last epochs (train.average_last)
                                                      last/      the latest state, to resume from

``train.result`` names which of best/ and averaged/ is the run's model (the one calibrated and reported).

``last/`` holds the model folder plus ``optimizer.safetensors`` and ``trainer.json`` (epoch, batch, step,
best score, RNG state); running the same command again resumes from it. Shuffling uses a generator
seeded by (seed, epoch), so a resumed run sees the same batches as an uninterrupted one.

Under ``torchrun --nproc_per_node=N -m tage_data.cli train ...`` every process trains on its share of each
global batch (``batch_size`` per process) with DistributedDataParallel (gloo on CPU, nccl on GPUs); rank 0
evaluates, writes checkpoints and tells the others when to stop.
"""

from __future__ import annotations

import json
import math
import random
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.distributed as dist

from tage_data.errors import InputError
from tage_data.corpus import iter_records
from tage_data.text import comma_list, identity_key

from .augment import NameSwaps, epoch_examples
from .checkpoint import build_model, init_from, save_model, write_json
from .config import Config, TrainConfig, statuses_of
from .data import Example, Labels, collate, load_examples
from .distributed import setup
from .encoders import load_encoder, load_tokenizer


@dataclass
class TrainResult:
    out: Path
    epochs: int
    steps: int
    best_epoch: int
    best_dev: dict
    minutes: float
    stopped_because: str
    calibration: object = None  # tage_model.calibration.Calibration of the run's model, when it was fitted
    averaged_dev: dict | None = None  # the dev scores of averaged/ (train.average_last), when it was written
    model: Path | None = None  # the run's model folder (train.result): best/ or averaged/
    model_dev: dict | None = None  # its dev scores


def seed_everything(seed: int) -> None:
    random.seed(seed)
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True, warn_only=True)


def _optimizer(model, cfg: Config) -> torch.optim.AdamW:
    enc = [p for n, p in model.named_parameters() if n.startswith("encoder.")]
    heads = [p for n, p in model.named_parameters() if not n.startswith("encoder.")]
    head_lr = cfg.train.head_lr if cfg.train.head_lr is not None else cfg.train.lr
    groups = [{"params": enc, "lr": cfg.train.lr}, {"params": heads, "lr": head_lr}]
    try:  # the same update in one kernel per step: 0.8x the time of a training step on our CPU (RESULTS.md)
        return torch.optim.AdamW(groups, weight_decay=cfg.train.weight_decay, fused=True)
    except (RuntimeError, TypeError):  # torch < 2.4 has no fused AdamW on the CPU
        return torch.optim.AdamW(groups, weight_decay=cfg.train.weight_decay)


def batch_order(lengths: list[int], per_step: int, generator: torch.Generator, bucket: bool) -> list[int]:
    """The order of one epoch's examples, read ``per_step`` at a time. With ``bucket``, each batch holds
    instructions of about the same length: a random order sorted by length (so equal lengths stay in random
    order), cut into batches, the full batches shuffled and a short one kept last."""
    order = torch.randperm(len(lengths), generator=generator).tolist()
    if not bucket:
        return order
    order.sort(key=lambda i: lengths[i])  # stable: ties keep the random order
    batches = [order[b: b + per_step] for b in range(0, len(order), per_step)]
    short = batches.pop() if len(batches[-1]) < per_step else None
    batches = [batches[i] for i in torch.randperm(len(batches), generator=generator).tolist()]
    return [i for batch in batches + ([short] if short else []) for i in batch]


def lr_factor(step: int, schedule: str, warmup: int, total: int) -> float:
    """Multiplier of the configured learning rates for optimiser step ``step`` (0-based) of ``total``."""
    if step < warmup:
        return (step + 1) / warmup
    if schedule == "constant":
        return 1.0
    return max(0.0, (total - step) / max(total - warmup, 1))


def _save_optimizer(path: Path, opt: torch.optim.Optimizer) -> None:
    from safetensors.torch import save_file

    sd = opt.state_dict()
    tensors = {f"state.{i}.{k}": v.detach().cpu().contiguous() for i, st in sd["state"].items()
               for k, v in st.items() if isinstance(v, torch.Tensor)}
    save_file(tensors, str(path), metadata={"param_groups": json.dumps(sd["param_groups"])})


def _load_optimizer(path: Path, opt: torch.optim.Optimizer) -> None:
    from safetensors import safe_open

    state: dict[int, dict] = {}
    with safe_open(str(path), framework="pt") as f:
        groups = json.loads(f.metadata()["param_groups"])
        for key in f.keys():
            _, i, name = key.split(".", 2)
            state.setdefault(int(i), {})[name] = f.get_tensor(key)
    opt.load_state_dict({"state": state, "param_groups": groups})


def evaluate_model(model, tokenizer, cfg: Config, labels: Labels, gold) -> dict:
    """Strict and span-exact scores of ``model`` on gold instructions (the model is put back in train mode)."""
    from tage_data.scoring import score_instructions
    from .predict import Parser

    was_training = model.training
    model.eval()
    preds = Parser(model, tokenizer, cfg, labels).parse_instructions(gold)
    model.train(was_training)
    return score_instructions(gold, preds, labels.vocabulary).as_dict()


def _summary(scores: dict) -> dict:
    keep = ("precision", "recall", "f1", "precision_grounded", "recall_grounded", "f1_grounded")
    out = {k: scores[k] for k in keep}
    if "span_exact" in scores:
        out["span_f1"] = scores["span_exact"]["tasks_and_arguments"]["f1"]
    return out


def train(cfg: Config, log=None) -> TrainResult:
    """Train as configured; resumes from ``<out>/last`` when it exists."""
    t = cfg.train
    if not t.corpus:
        raise InputError("no training corpus given", fix="set train.corpus=<corpus folder> (e.g. from `tage import tage-release`)")
    if t.result == "averaged" and not t.average_last:
        raise InputError("train.result=averaged needs averaged/, and train.average_last is 0",
                         fix="set train.average_last=N (the last N epochs are averaged), or train.result=best")
    rank, world, device = setup()
    main = rank == 0
    log = log or (lambda s: print(s, file=sys.stderr)) if main else (lambda s: None)
    if t.threads:
        torch.set_num_threads(t.threads)
    seed_everything(t.seed)
    out = Path(t.out)

    labels = Labels.default(t.vocabulary)
    statuses = statuses_of(t.statuses)
    skipped: list[str] = []
    no_layer: list[str] = []
    train_splits, excluded = comma_list(t.train_split), []
    train_ex = load_examples(t.corpus, train_splits, labels, skipped, statuses, t.ungrounded, no_layer,
                             texts_of(t.corpus, t.exclude_texts_of, train_splits, log), excluded)
    if excluded:
        log(f"left out {len(excluded)} training instructions whose text is also in split "
            f"{' or '.join(comma_list(t.exclude_texts_of))} (e.g. {excluded[0]})")
    if t.learns_dev:
        log(f"the dev split {t.dev_split!r} is also trained on: its scores and best/ measure instructions the model "
            f"learned" + ("" if t.result == "averaged" else "; train.result=averaged does not depend on them"))
    if no_layer:
        log(f"{len(no_layer)} of {len(train_ex)} training instructions have no {t.vocabulary} layer (e.g. "
            f"{no_layer[0]}): " + ("they teach the grounding head that nothing in them is an object "
                                   "(train.ungrounded=outside; use unknown if they were never grounded)"
                                   if t.ungrounded == "outside" else "no grounding target (train.ungrounded=unknown)"))
    if t.limit_train:
        train_ex = train_ex[: t.limit_train]
    if extra := extra_examples(t, labels, log):
        log(f"training on {len(train_ex) + len(extra)} instructions: {len(train_ex)} of the corpus, {len(extra)} of "
            f"extra corpora")
        train_ex = train_ex + extra
    dev_gold = [r.instruction for r in iter_records(t.corpus)
                if (i := r.instruction).split == t.dev_split and (statuses is None or i.status in statuses)]
    if not dev_gold:
        raise InputError(f"no instructions of split {t.dev_split!r}" + (f" with status {t.statuses}" if statuses else ""),
                         file=t.corpus, fix="set train.dev_split (or train.statuses)")
    for s in skipped[:5]:
        log(f"skipped (cannot be encoded): {s}")

    tokenizer = load_tokenizer(cfg.encoder)
    model = build_model(cfg, load_encoder(cfg.encoder), labels).to(device)
    opt = _optimizer(model, cfg)
    base_lrs = [g["lr"] for g in opt.param_groups]
    state = {"epoch": 0, "batch": 0, "step": 0, "best": -1.0, "best_epoch": -1, "bad_epochs": 0, "history": []}
    average: dict[str, torch.Tensor] = {}  # train.average_last: the sum of the end-of-epoch weights so far

    last = out / "last"
    if (last / "trainer.json").exists():
        from safetensors.torch import load_file

        saved = json.loads((last / "config.json").read_text(encoding="utf-8"))
        if _comparable(saved) != _comparable(cfg.to_dict()):
            raise InputError("the run folder holds a different configuration", file=str(out / "config.json"),
                             fix="use a new train.out, or the same config to resume")
        model.load_state_dict(load_file(str(last / "model.safetensors")))
        _load_optimizer(last / "optimizer.safetensors", opt)
        state = json.loads((last / "trainer.json").read_text(encoding="utf-8"))
        rng = load_file(str(last / "rng.safetensors"))
        torch.set_rng_state(rng["torch"])
        if (last / AVERAGE_FILE).exists():
            average = load_file(str(last / AVERAGE_FILE))
        log(f"resuming from {last}: epoch {state['epoch'] + 1}, batch {state['batch']}, step {state['step']}")
    else:
        if t.init_from:  # every rank: DDP checks that all start from the same weights
            init_from(model, t.init_from, cfg, labels)
            log(f"starting from the weights of {t.init_from}")
        if main:
            out.mkdir(parents=True, exist_ok=True)
            write_json(out / "config.json", cfg.to_dict())

    net = model
    if world > 1:
        net = torch.nn.parallel.DistributedDataParallel(model, find_unused_parameters=True)

    def save_last() -> None:
        from safetensors.torch import save_file

        def training_state(folder: Path) -> None:
            _save_optimizer(folder / "optimizer.safetensors", opt)
            save_file({"torch": torch.get_rng_state()}, str(folder / "rng.safetensors"))
            if average:
                save_file(average, str(folder / AVERAGE_FILE))
            (folder / "trainer.json").write_text(json.dumps(state, indent=2) + "\n", encoding="utf-8")

        save_model(last, model, cfg, labels, tokenizer, extra=training_state)

    per_step = t.batch_size * world
    lengths = [len(e.tokens) for e in train_ex]  # (before name swaps: a batch's lengths are close, not equal)
    swaps = NameSwaps.build(labels, train_ex, t.augment_classes) if t.augment > 0 else None
    if swaps is not None and swaps.roles is None:
        log(f"name swaps (train.augment={t.augment}): {len(swaps)} classes with more than one name")
    elif swaps is not None:
        log(f"name swaps (train.augment={t.augment}, across the classes of an argument type): "
            f"{len(swaps.roles)} argument types, {len(swaps)} classes with names")
    elif t.augment_classes != "same":
        log(f"train.augment_classes={t.augment_classes} does nothing while train.augment is 0: set train.augment=0.2")
    total_steps = t.epochs * math.ceil(len(train_ex) / per_step)  # every epoch has this many batches
    start_time, stopped = time.monotonic(), "epochs"
    progress = _progress(main and t.progress)
    with progress:
        while state["epoch"] < t.epochs:
            epoch = state["epoch"]
            g = torch.Generator().manual_seed(t.seed * 1000 + epoch)
            order = batch_order(lengths, per_step, g, t.bucket)
            example = epoch_examples(train_ex, swaps, t.augment, t.seed, epoch)
            if world > 1 and len(order) % per_step:  # every rank needs the same number of batches
                order += order[: per_step - len(order) % per_step]
            n_batches = math.ceil(len(order) / per_step)
            task = progress.add_task(f"epoch {epoch + 1}", total=n_batches, completed=state["batch"], info="")
            net.train()
            running, seen = 0.0, 0
            for b in range(state["batch"], n_batches):
                chunk = order[b * per_step: (b + 1) * per_step][rank::world]
                batch = collate([example(i) for i in chunk], tokenizer, cfg.encoder.pooling,
                                cfg.encoder.max_subwords).to(device)
                losses = net(batch)
                opt.zero_grad(set_to_none=True)
                losses["loss"].backward()
                if t.grad_clip:
                    torch.nn.utils.clip_grad_norm_(model.parameters(), t.grad_clip)
                factor = lr_factor(state["step"], t.schedule, t.warmup_steps, total_steps)
                for group, base in zip(opt.param_groups, base_lrs):
                    group["lr"] = base * factor
                opt.step()
                state["step"] += 1
                state["batch"] = b + 1
                running, seen = running + float(losses["loss"].detach()), seen + 1
                progress.update(task, advance=1, info=f"loss {running / seen:.3f}  best dev F1 {max(state['best'], 0):.3f}")
                if t.max_steps and state["step"] >= t.max_steps:
                    stopped = "max_steps"
                    break
                if t.max_minutes and _agree((time.monotonic() - start_time) / 60 >= t.max_minutes, world):
                    stopped = "max_minutes"
                    break
            finished_epoch = state["batch"] >= n_batches
            stop = torch.zeros(1)
            if main:
                scores = _summary(evaluate_model(model, tokenizer, cfg, labels, dev_gold))
                entry = {"epoch": epoch + 1, "step": state["step"], "loss": round(running / max(seen, 1), 4),
                         "lr": [g["lr"] for g in opt.param_groups],  # encoder, heads: after the last step
                         "minutes": round((time.monotonic() - start_time) / 60, 2), "dev": scores}
                state["history"].append(entry)
                value = scores[t.select_on]
                if value > state["best"]:
                    state["best"], state["best_epoch"], state["bad_epochs"] = value, epoch + 1, 0
                    save_model(out / "best", model, cfg, labels, tokenizer, metrics=entry)
                elif finished_epoch:
                    state["bad_epochs"] += 1
                progress.update(task, info=f"loss {entry['loss']:.3f}  dev F1 {scores['f1']:.3f} "
                                           f"(grounded {scores['f1_grounded']:.3f})  best {state['best']:.3f}")
                if finished_epoch:
                    state["epoch"], state["batch"] = epoch + 1, 0
                    if t.average_last and epoch + 1 > t.epochs - t.average_last:
                        add_weights(average, model)
                save_last()
                write_json(out / "history.json", {"history": state["history"]})
                line = (f"epoch {epoch + 1}: step {state['step']}, loss {entry['loss']:.3f}, dev F1 {scores['f1']:.4f} "
                        f"(grounded {scores['f1_grounded']:.4f}), {entry['minutes']:.1f} min")
                progress.console.print(line) if t.progress else log(line)
                if state["bad_epochs"] >= t.patience:
                    stopped = "early_stopping"
                stop[0] = float(stopped != "epochs" or not finished_epoch)
            elif finished_epoch:
                state["epoch"], state["batch"] = epoch + 1, 0
            if world > 1:
                dist.broadcast(stop, src=0)
            if stop.item():
                break
    minutes = (time.monotonic() - start_time) / 60
    best_dev: dict = {}
    calibration = averaged_dev = model_dir = model_dev = None
    if main:
        best_entry = max(state["history"], key=lambda e: e["dev"][t.select_on]) if state["history"] else {}
        best_dev = best_entry.get("dev", {})
        log(f"stopped ({stopped}) after {state['step']} steps, {minutes:.1f} min; best dev {t.select_on} "
            f"{state['best']:.4f} (epoch {state['best_epoch']}) in {out / 'best'}")
        if average and stopped == "epochs":  # a run stopped early may be resumed: its average is not complete
            averaged_dev = save_averaged(out / "averaged", model, average, cfg, labels, tokenizer, dev_gold, log)
        if t.result == "averaged" and averaged_dev is not None:
            model_dir, model_dev = out / "averaged", averaged_dev
        elif (out / "best").is_dir():
            if t.result == "averaged":
                again = " (run the same command again to finish the schedule)" if stopped != "early_stopping" else ""
                log(f"no averaged/: the run stopped ({stopped}) before its last epoch; its model is best/{again}")
            model_dir, model_dev = out / "best", best_dev
        if t.calibrate and cfg.model.kind == "tage" and model_dir is not None:
            if t.learns_dev:  # temperatures fitted on learned instructions would make the scores overconfident
                log(f"not calibrated: the model learned the dev split; fit its scores on held-out instructions "
                    f"with `tage calibrate --model {model_dir} --corpus CORPUS --split SPLIT`")
            else:
                calibration = calibrate_folder(model_dir, dev_gold, corpus=t.corpus, split=t.dev_split, log=log)
    if world > 1:
        dist.barrier()
    return TrainResult(out, state["epoch"], state["step"], state["best_epoch"], best_dev, minutes, stopped, calibration,
                       averaged_dev, model_dir, model_dev)


def texts_of(corpus: str, splits: str, train_splits: tuple[str, ...], log) -> frozenset[str]:
    """The identity keys of the texts of ``splits`` (train.exclude_texts_of), to be kept out of training."""
    names = comma_list(splits)
    if clash := [s for s in names if s in train_splits]:
        raise InputError(f"train.exclude_texts_of names a training split: {', '.join(clash)}",
                         fix="name the splits you score on (e.g. test), not those you train on")
    keys: dict[str, set[str]] = {s: set() for s in names}
    for rec in iter_records(corpus) if names else ():
        if rec.instruction.split in keys:
            keys[rec.instruction.split].add(identity_key(rec.instruction.text))
    for name in (s for s, k in keys.items() if not k):  # a corpus without a test split, or a misspelt name
        log(f"train.exclude_texts_of: the corpus has no split {name!r}, so it keeps nothing out of training")
    return frozenset().union(*keys.values())


def extra_examples(t: TrainConfig, labels: Labels, log) -> list[Example]:
    """The training examples of ``train.extra_corpora`` (see :class:`~tage_model.config.TrainConfig`), each corpus
    reported in one line: how many it gives, and what it leaves out and why."""
    from tage_data.model import Status

    names = comma_list(t.extra_corpora)
    if not names:
        return []
    fix = "train.extra_corpora: a comma list of corpus folders other than train.corpus (e.g. from `tage import huric`)"
    seen = {identity_key(r.instruction.text) for r in iter_records(t.corpus)}
    statuses = statuses_of(t.statuses) or frozenset({Status.done})
    wanted = comma_list(t.extra_splits) or None
    out: list[Example] = []
    for name in names:
        path = Path(name)
        if not path.exists():
            raise InputError("no such extra corpus", file=name, fix=fix)
        if path.resolve() == Path(t.corpus).resolve():
            raise InputError("this extra corpus is the training corpus itself", file=name, fix=fix)
        chosen = [r.instruction for r in iter_records(path) if wanted is None or r.instruction.split in wanted]
        other_status = [i.id for i in chosen if i.status not in statuses]
        skipped: list[str] = []
        no_layer: list[str] = []
        excluded: list[str] = []
        try:
            examples = load_examples(path, wanted, labels, skipped, statuses, "unknown", no_layer, frozenset(seen),
                                     excluded)
        except InputError as e:  # its fix names the main corpus's settings
            raise InputError(e.message, file=e.file, line=e.line,
                             fix="check the split names and statuses with `tage stats`, or set train.extra_splits "
                                 "(empty: every split) / train.statuses") from None
        seen |= {identity_key(i.text) for i in chosen if i.status in statuses}
        which = f"split {', '.join(wanted)}" if wanted else "every split"
        said = [f"{name}: {len(examples)} instructions of {which} learned"]
        if excluded:
            said.append(f"{len(excluded)} left out because the main corpus or an earlier extra corpus has its text "
                        f"(e.g. {excluded[0]})")
        if other_status:
            said.append(f"{len(other_status)} left out for their status (only "
                        f"{', '.join(sorted(s.value for s in statuses))} ones are learned; e.g. {other_status[0]})")
        if no_layer:
            said.append(f"{len(no_layer)} without a {t.vocabulary} layer: no grounding target (e.g. {no_layer[0]})")
        log("; ".join(said))
        for s in skipped[:5]:
            log(f"skipped (cannot be encoded): {s}")
        out += examples
    return out


AVERAGE_FILE = "average.safetensors"  # in last/: the running sum behind averaged/, so that a resumed run keeps it


def add_weights(total: dict[str, torch.Tensor], model) -> None:
    """Add the model's floating-point weights to ``total`` (and count the addition under ``"__count__"``)."""
    for name, value in model.state_dict().items():
        if value.is_floating_point():
            v = value.detach().to("cpu", torch.float32)
            total[name] = total[name] + v if name in total else v.clone()
    total["__count__"] = total.get("__count__", torch.zeros(1)) + 1


def save_averaged(folder: Path, model, total: dict[str, torch.Tensor], cfg, labels, tokenizer, dev_gold, log) -> dict:
    """Save the mean of the summed weights as a model folder; returns its dev scores (also in its metrics)."""
    n = float(total["__count__"])
    state = model.state_dict()
    mean = {k: (total[k] / n).to(state[k].dtype) if k in total else v for k, v in state.items()}
    model.load_state_dict(mean)
    scores = _summary(evaluate_model(model, tokenizer, cfg, labels, dev_gold))
    save_model(folder, model, cfg, labels, tokenizer, metrics={"averaged_epochs": int(n), "dev": scores})
    log(f"averaged the last {int(n)} epochs: dev F1 {scores['f1']:.4f} (grounded {scores['f1_grounded']:.4f}); "
        f"model in {folder}")
    return scores


def calibrate_folder(folder: Path, gold, *, corpus: str, split: str | None, log=None):
    """Fit the temperatures of the model in ``folder`` on ``gold`` and store them there (calibration.json)."""
    from .calibration import calibrate, save_calibration
    from .predict import Parser

    parser = Parser.from_pretrained(folder, precision="float32")  # as the dev evaluations during training
    parser.calibration = None  # fitted from the raw distributions, whatever was stored before
    cal = calibrate(parser, gold, corpus=corpus, split=split)
    save_calibration(folder, cal)
    if log:
        t, b, a = cal.temperatures, cal.ece_before, cal.ece_after
        log(f"calibrated on {split} ({len(gold)} instructions): temperatures task {t.task:g}, argument {t.argument:g}, "
            f"grounding {t.grounding:g}; ECE {b['all']:.3f} -> {a['all']:.3f}")
    return cal


RUNTIME_KEYS = ("epochs", "max_minutes", "max_steps", "progress", "patience", "threads")


def _comparable(cfg: dict) -> dict:
    """A config without the keys that may change between a run and its resumption."""
    out = json.loads(json.dumps(cfg))
    for k in RUNTIME_KEYS:
        out["train"].pop(k, None)
    return out


def _agree(flag: bool, world: int) -> bool:
    """Rank 0's answer, on every rank (so all ranks leave the batch loop together)."""
    if world == 1:
        return flag
    x = torch.tensor([float(flag)])
    dist.broadcast(x, src=0)
    return bool(x.item())


def _progress(enabled: bool):
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TextColumn("{task.fields[info]}"), console=Console(stderr=True), disable=not enabled)
