"""Seconds per training step of the tagE recipe, and what each of this toolkit's four speed changes buys, measured
as ratios in one run (issue 16: training to the selected checkpoint in 30 minutes on 2 cores without AMX).

    .venv/bin/python benchmarks/bench_train_step.py [--steps 20] [--threads 1] [--repeat 2]

The four changes, each switched on and off here on the same weights and batches:

* ``unbind``: the span detectors' BiLSTM takes its per-word gate inputs with ``x.unbind(0)``. Before, it indexed
  ``x[step]``, whose backward builds a zero tensor the size of all the gates for every word: quadratic in the
  words, and 23% of a step on the release in the profile of session 6.
* ``fused``: AdamW's update in one fused kernel (``fused=True``, torch >= 2.4) instead of a loop over the
  parameters (the same update).
* ``bucket``: ``train.bucket``, batches of instructions of about the same length (tage_model/train.py
  ``batch_order``), so the recurrences run over fewer padded words. Unlike the other two it changes which
  instructions share a batch, so it is part of the recipe (benchmarks/RESULTS.md has its F1).
* ``pack``: the encoder packs a batch's instructions into as few rows as they fill (tage_model/model.py
  ``Encoder``, ``pack_rows``) instead of running the padding through its matrix products. The same outputs.

Each configuration runs ``--steps`` forward + backward + optimiser steps on the same release training batches
(of one epoch's order), the configurations taking turns, ``--repeat`` times; printed: mean seconds a step and
the ratio to the old code (indexed, loop AdamW, random batches, padded encoder), with the CPU's flags. Needs the release
under ../shared (skips cleanly when absent).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT / ".." / "shared"
sys.path.insert(0, str(ROOT))

from bench_inference import cpu_flags, cpu_name  # noqa: E402


def indexed_forward(self, prep, vector):
    """The BiLSTM's forward as it was before session 6 (x[step] in the loop), to time against."""
    import torch
    import torch.nn.functional as F

    N, _, X, G = prep.gates.shape
    size = self.size
    x = prep.gates + F.linear(vector, self.w_vector).view(X, 2, G).transpose(0, 1)
    h = x.new_zeros(2, X, size)
    c = x.new_zeros(2, X, size)
    outs = []
    for step in range(N):
        g = torch.baddbmm(x[step], h, self.w_hidden)
        i, f, o = torch.sigmoid(g[..., : 3 * size]).chunk(3, dim=-1)
        c = torch.addcmul(f * c, i, torch.tanh(g[..., 3 * size:]))
        h = o * torch.tanh(c)
        outs.append(h)
    out = torch.stack(outs, dim=2)
    backward = out[1].gather(1, prep.reverse[:, :, None].expand(X, N, size))
    return torch.cat([out[0], backward], dim=-1) * prep.mask[:, :, None]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20, help="timed steps per configuration and repetition")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    release = SHARED / "corpora" / "tage-release"
    if not release.is_dir():
        print(f"skipped: the tagE release is not at {release}")
        return

    import torch

    from tage_data.converters.release import import_release
    from tage_model import model as tage_model_module
    from tage_model.checkpoint import build_model
    from tage_model.config import load_config
    from tage_model.data import Labels, collate, load_examples
    from tage_model.encoders import load_encoder, load_tokenizer
    from tage_model.train import _optimizer, batch_order

    torch.set_num_threads(args.threads)
    cfg = load_config(ROOT / "tage_model" / "configs" / "tage.toml")
    labels = Labels.default(cfg.train.vocabulary)
    with tempfile.TemporaryDirectory() as tmp:
        import_release(release, Path(tmp) / "corpus")
        examples = load_examples(Path(tmp) / "corpus", "train", labels)
    tokenizer = load_tokenizer(cfg.encoder)
    torch.manual_seed(13)
    model = build_model(cfg, load_encoder(cfg.encoder), labels)
    model.train()
    lengths = [len(e.tokens) for e in examples]
    size = cfg.train.batch_size

    def batches(bucket: bool) -> list:
        order = batch_order(lengths, size, torch.Generator().manual_seed(13_000), bucket)
        cut = [order[b: b + size] for b in range(0, len(order), size)]
        return [collate([examples[i] for i in chunk], tokenizer, cfg.encoder.pooling, cfg.encoder.max_subwords)
                for chunk in cut[: args.steps]]

    data = {False: batches(False), True: batches(True)}
    optimisers = {True: _optimizer(model, cfg)}
    optimisers[False] = torch.optim.AdamW([{"params": g["params"], "lr": g["lr"]} for g in optimisers[True].param_groups],
                                          weight_decay=cfg.train.weight_decay, foreach=False)  # the loop
    if optimisers[True].defaults.get("fused") is not True:
        print("note: this torch has no fused AdamW on the CPU; 'fused' below is the loop")
    unbind_forward = tage_model_module.BiLSTM.forward
    # (unbind, fused, bucket, pack): the old code first, then each change added in turn, then the shipped
    # recipe's (random batches) without and with packing, then all four
    configs = [(False, False, False, False), (True, False, False, False), (False, True, False, False),
               (False, False, True, False), (False, False, False, True), (True, True, False, False),
               (True, True, False, True), (True, True, True, True)]
    times: dict[tuple, list[float]] = {c: [] for c in configs}

    def run(config) -> float:
        unbind, fused, bucket, pack = config
        tage_model_module.BiLSTM.forward = unbind_forward if unbind else indexed_forward
        tage_model_module.Encoder.pack = pack
        opt = optimisers[fused]
        t0 = time.perf_counter()
        for batch in data[bucket]:
            loss = model(batch)["loss"]
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
        return (time.perf_counter() - t0) / len(data[bucket])

    for config in configs:  # warm-up: the first steps of a process are slow
        run(config)
    for _ in range(args.repeat):
        for config in configs:
            times[config].append(run(config))
    tage_model_module.BiLSTM.forward = unbind_forward
    tage_model_module.Encoder.pack = True

    def name(config) -> str:
        parts = [n for n, on in zip(("unbind", "fused AdamW", "bucketed batches", "packed encoder"), config) if on]
        return " + ".join(parts) or "old code (indexed, loop AdamW, random batches, padded encoder)"

    base = statistics.mean(times[configs[0]])
    flags = cpu_flags()
    print(f"{cpu_name()}; {flags}; {args.threads} thread(s); {args.steps} steps x {args.repeat}; "
          f"release train batches of {size}")
    for config in configs:
        mean = statistics.mean(times[config])
        spread = ", ".join(f"{t:.3f}" for t in times[config])
        print(f"  {name(config):48s} {mean:.3f} s a step ({spread})  {mean / base:.2f}x  [{flags}]")


if __name__ == "__main__":
    main()
