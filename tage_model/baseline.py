"""The baseline: BIO sequence labelling over the same encoder (the paper's "BERT" row).

Three token classifiers over the word states: task spans (B-/I-<task type>), argument spans
(B-/I-<argument type>) and grounding tags. A flat tag sequence cannot express the nesting, so each
argument is attached to the nearest task before it (else the first task after it), and an argument span
can belong to only one task and carry only one type. These are exactly the limits the nested decoders lift.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from tage_data.grounding import chunks

from .config import ModelConfig
from .data import Batch, Labels
from .model import Encoder, _nll, bio_tags


def _bio_names(types: tuple[str, ...]) -> list[str]:
    out = ["O"]
    for t in types[1:]:  # types[0] is EOS, which the baseline does not need
        out += [f"B-{t}", f"I-{t}"]
    return out


class BioTagger(nn.Module):
    def __init__(self, cfg: ModelConfig, bert: nn.Module, labels: Labels):
        super().__init__()
        self.cfg, self.labels = cfg, labels
        H = bert.config.hidden_size
        self.encoder = Encoder(bert)
        self.dropout = nn.Dropout(cfg.dropout)
        self.task_head = nn.Linear(H, 2 * (len(labels.task_types) - 1) + 1)
        self.arg_head = nn.Linear(H, 2 * (len(labels.argument_types) - 1) + 1)
        self.grounding = nn.Linear(H, len(labels.tags))

    def heads(self, batch: Batch):
        h = self.dropout(self.encoder(batch.input_ids, batch.attention_mask, batch.pool))  # (B,N,H)
        return self.task_head(h), self.arg_head(h), self.grounding(h)  # (B,N,2T+1), (B,N,2A+1), (B,N,K)

    def forward(self, batch: Batch) -> dict[str, torch.Tensor]:
        task, arg, ground = self.heads(batch)
        mask, n = batch.word_mask, batch.word_mask.sum()
        loss_t = _nll(F.log_softmax(task, -1), batch.task_bio, mask) / n
        loss_a = _nll(F.log_softmax(arg, -1), batch.arg_bio, mask) / n
        loss_g = _nll(F.log_softmax(ground, -1), batch.tags, batch.tag_mask) / batch.tag_mask.sum().clamp(min=1)
        return {"loss": loss_t + loss_a + loss_g, "task": loss_t.detach(), "argument": loss_a.detach(),
                "grounding": loss_g.detach()}

    @torch.no_grad()
    def parse(self, batch: Batch) -> list[dict]:
        # the most probable valid BIO sequence of each head (model.bio_tags: the argmax where it is valid)
        task, arg, ground = (bio_tags(x, batch.word_mask).tolist() for x in self.heads(batch))
        task_names, arg_names = _bio_names(self.labels.task_types), _bio_names(self.labels.argument_types)
        t_index = {n: i for i, n in enumerate(self.labels.task_types)}
        a_index = {n: i for i, n in enumerate(self.labels.argument_types)}
        out = []
        for b, n in enumerate(batch.lengths.tolist()):
            tasks = [(c.start, c.end, t_index[c.label], []) for c in chunks([task_names[i] for i in task[b][:n]])]
            for c in chunks([arg_names[i] for i in arg[b][:n]]):
                if not tasks:
                    break
                before = [t for t in tasks if t[1] < c.start]
                owner = before[-1] if before else tasks[0]
                owner[3].append((c.start, c.end, a_index[c.label]))
            out.append({"tasks": tasks, "tags": ground[b][:n]})
        return out
