"""The tagE model (Sarkar et al., EMNLP 2023 Findings, "Proposed Framework"), in one file.

    words ──encoder──> h (B,N,H) ──FFN──> grounding BIO tags g (B,N,K)
    task decoder (LSTM):      step j: [attention(h); Σ previous task vectors b] -> task hidden hT_j
      task span detector:     BiLSTM([h; hT_j]) -> p(start), p(end), span vector u_j, task type v_j -> b_j = [u_j; t_j]
    argument decoder (LSTM):  per task j, step k: [hT_j; attention([h; g]); Σ previous argument vectors c]
      argument span detector: BiLSTM([h; g; hA_jk]) -> p(start), p(end), argument type -> c_jk

EOS is type 0 of both type classifiers; decoding stops there. Shapes: B batch, N words, H encoder size,
K grounding tags, D decoder size, T task steps, A argument steps, M tasks of the whole batch.

Batching: the argument decoder of task j reads only the task hidden vector hT_j and the encoder states,
never another task's arguments, so after the task decoder has run, the argument decoders of *all* tasks of
the batch run together as one batch of M sequences. This computes exactly the nested loop of the paper's
Algorithm 1, in T + A batched steps instead of T x A. The argument decoder starts from a zero state for
every task.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence

from .config import ModelConfig
from .data import Batch, Labels

NEG = -1e9  # masked score: exp() is 0, and 0 * NEG stays finite (unlike -inf)


class Encoder(nn.Module):
    """A BERT-family model; word vectors are pooled from sub-words by the batch's pooling matrix."""

    def __init__(self, bert: nn.Module):
        super().__init__()
        self.bert = bert
        self.dim = bert.config.hidden_size

    def forward(self, input_ids, attention_mask, pool):
        sub = self.bert(input_ids=input_ids, attention_mask=attention_mask).last_hidden_state  # (B,S,H)
        return torch.bmm(pool, sub)  # (B,N,S) @ (B,S,H) -> (B,N,H)


class Attention(nn.Module):
    """Additive (Bahdanau) attention of a decoder state over token states."""

    def __init__(self, key_dim: int, query_dim: int, size: int):
        super().__init__()
        self.key = nn.Linear(key_dim, size, bias=False)
        self.query = nn.Linear(query_dim, size)
        self.v = nn.Linear(size, 1, bias=False)

    def forward(self, query, keys, values, mask):
        # query (X,Q); keys = self.key(values) precomputed once (X,N,size); values (X,N,V); mask (X,N)
        score = self.v(torch.tanh(keys + self.query(query)[:, None, :])).squeeze(-1)  # (X,N)
        weights = F.softmax(score.masked_fill(~mask, NEG), dim=-1)  # (X,N)
        return torch.bmm(weights[:, None, :], values).squeeze(1)  # (X,V)


class SpanDetector(nn.Module):
    """BiLSTM over [token states; decoder hidden] -> log p(start), log p(end), type, and the span's vector."""

    def __init__(self, in_dim: int, hidden: int, n_types: int, type_dim: int, dropout: float):
        super().__init__()
        self.lstm = nn.LSTM(in_dim + hidden, hidden // 2, batch_first=True, bidirectional=True)
        width = 2 * (hidden // 2)
        self.start = nn.Linear(width, 1)
        self.end = nn.Linear(width, 1)
        self.classify = nn.Linear(2 * width + hidden, n_types)
        self.type_embedding = nn.Embedding(n_types, type_dim)
        self.dropout = nn.Dropout(dropout)
        self.out_dim = 2 * width + type_dim

    def forward(self, states, hidden, mask, lengths):
        # states (X,N,I); hidden (X,D); mask (X,N); lengths (X,) on CPU
        X, N, _ = states.shape
        x = torch.cat([states, hidden[:, None, :].expand(X, N, hidden.size(-1))], dim=-1)  # (X,N,I+D)
        # Packing keeps padding out of the backward direction: a padded word never changes a real one.
        packed = pack_padded_sequence(x, lengths, batch_first=True, enforce_sorted=False)
        out, _ = self.lstm(packed)
        out, _ = pad_packed_sequence(out, batch_first=True, total_length=N)  # (X,N,W)
        out = self.dropout(out)
        start = F.log_softmax(self.start(out).squeeze(-1).masked_fill(~mask, NEG), dim=-1)  # (X,N)
        end = F.log_softmax(self.end(out).squeeze(-1).masked_fill(~mask, NEG), dim=-1)  # (X,N)
        # Span vector from the normalised scores (Nayak & Ng 2020): expected start and end states.
        u = torch.cat([torch.bmm(start.exp()[:, None, :], out).squeeze(1),
                       torch.bmm(end.exp()[:, None, :], out).squeeze(1)], dim=-1)  # (X,2W)
        type_logp = F.log_softmax(self.classify(torch.cat([u, hidden], dim=-1)), dim=-1)  # (X,C)
        type_vec = type_logp.exp() @ self.type_embedding.weight  # (X,E): soft type embedding
        return start, end, type_logp, torch.cat([u, type_vec], dim=-1)  # ..., (X,2W+E)


@dataclass
class Steps:
    """Per-step outputs of one decoder: log-probabilities and hidden states."""

    start: torch.Tensor  # (X,S,N)
    end: torch.Tensor  # (X,S,N)
    type: torch.Tensor  # (X,S,C)
    hidden: torch.Tensor  # (X,S,D)


def _stack(outs: list[tuple]) -> Steps:
    return Steps(*(torch.stack(parts, dim=1) for parts in zip(*outs)))


def best_spans(start, end, mask):
    """Greedy span choice: start <= end maximising p(start) p(end). start, end (X,N) log-probs; mask (X,N)."""
    X, N = start.shape
    score = start[:, :, None] + end[:, None, :]  # (X,N,N): log p(s) + log p(e)
    ok = torch.ones(N, N, dtype=torch.bool, device=start.device).triu()[None] & mask[:, :, None] & mask[:, None, :]
    flat = score.masked_fill(~ok, 4 * NEG).flatten(1).argmax(-1)  # (X,)
    return flat // N, flat % N


def _nll(logp, target, keep):
    """Sum of -log p(target) over the kept positions. logp (..., C), target (...), keep (...) bool."""
    picked = logp.gather(-1, target.unsqueeze(-1)).squeeze(-1)
    return -torch.where(keep, picked, torch.zeros_like(picked)).sum()


class TagE(nn.Module):
    def __init__(self, cfg: ModelConfig, bert: nn.Module, labels: Labels):
        super().__init__()
        self.cfg, self.labels = cfg, labels
        H, D, K = bert.config.hidden_size, cfg.hidden, len(labels.tags)
        self.encoder = Encoder(bert)
        self.dropout = nn.Dropout(cfg.dropout)
        self.grounding = nn.Linear(H, K)
        arg_in = H + (K if cfg.grounding_feeds_arguments else 0)
        self.task_spans = SpanDetector(H, D, len(labels.task_types), cfg.type_dim, cfg.dropout)
        self.task_attention = Attention(H, D, cfg.attention)
        self.task_cell = nn.LSTMCell(H + self.task_spans.out_dim, D)
        self.arg_spans = SpanDetector(arg_in, D, len(labels.argument_types), cfg.type_dim, cfg.dropout)
        self.arg_attention = Attention(arg_in, 2 * D, cfg.attention)  # query: [argument state; task hidden]
        self.arg_cell = nn.LSTMCell(D + arg_in + self.arg_spans.out_dim, D)

    # -- the three parts ---------------------------------------------------------------------------------
    def encode(self, batch: Batch):
        h = self.dropout(self.encoder(batch.input_ids, batch.attention_mask, batch.pool))  # (B,N,H)
        return h, self.grounding(h)  # (B,N,H), (B,N,K) grounding logits

    def argument_states(self, h, ground_logits):
        if not self.cfg.grounding_feeds_arguments:
            return h
        return torch.cat([h, F.softmax(ground_logits, dim=-1)], dim=-1)  # (B,N,H+K)

    def decode_tasks(self, h, mask, lengths, steps: int, greedy: bool = False) -> Steps:
        B, D = h.size(0), self.cfg.hidden
        state = (h.new_zeros(B, D), h.new_zeros(B, D))
        previous = h.new_zeros(B, self.task_spans.out_dim)  # Σ b_j so far (b_0 = 0)
        keys = self.task_attention.key(h)  # (B,N,att)
        done = torch.zeros(B, dtype=torch.bool, device=h.device)
        outs = []
        for _ in range(steps):
            context = self.task_attention(state[0], keys, h, mask)  # (B,H)
            state = self.task_cell(torch.cat([context, previous], dim=-1), state)  # (B,D) x2
            start, end, type_logp, vec = self.task_spans(h, state[0], mask, lengths)
            previous = previous + vec
            outs.append((start, end, type_logp, state[0]))
            if greedy:
                done = done | (type_logp.argmax(-1) == 0)
                if bool(done.all()):
                    break
        return _stack(outs)

    def decode_arguments(self, states, mask, lengths, task_hidden, steps: int, greedy: bool = False) -> Steps:
        # states (M,N,I): token states of each task's instruction; task_hidden (M,D)
        M, D = states.size(0), self.cfg.hidden
        state = (states.new_zeros(M, D), states.new_zeros(M, D))
        previous = states.new_zeros(M, self.arg_spans.out_dim)  # Σ c_jk so far
        keys = self.arg_attention.key(states)
        done = torch.zeros(M, dtype=torch.bool, device=states.device)
        outs = []
        for _ in range(steps):
            context = self.arg_attention(torch.cat([state[0], task_hidden], dim=-1), keys, states, mask)
            state = self.arg_cell(torch.cat([task_hidden, context, previous], dim=-1), state)
            start, end, type_logp, vec = self.arg_spans(states, state[0], mask, lengths)
            previous = previous + vec
            outs.append((start, end, type_logp, state[0]))
            if greedy:
                done = done | (type_logp.argmax(-1) == 0)
                if bool(done.all()):
                    break
        return _stack(outs)

    # -- training ----------------------------------------------------------------------------------------
    def forward(self, batch: Batch) -> dict[str, torch.Tensor]:
        """The joint loss: task + argument + grounding NLL, each a mean over its real steps / words."""
        h, ground = self.encode(batch)
        mask, lengths = batch.word_mask, batch.lengths
        loss_g = _nll(F.log_softmax(ground, -1), batch.tags, mask) / mask.sum()

        T, A = batch.task_start.size(1), batch.arg_start.size(2)
        t = self.decode_tasks(h, mask, lengths, T)
        loss_t = (_nll(t.type, batch.task_type, batch.task_step)
                  + _nll(t.start, batch.task_start, batch.task_span)
                  + _nll(t.end, batch.task_end, batch.task_span)) / batch.task_step.sum()

        bi, ji = batch.task_span.nonzero(as_tuple=True)  # the M real tasks of the batch
        if bi.numel():
            a = self.decode_arguments(self.argument_states(h, ground)[bi], mask[bi], lengths[bi.cpu()],
                                      t.hidden[bi, ji], A)
            step, span = batch.arg_step[bi, ji], batch.arg_span[bi, ji]  # (M,A)
            loss_a = (_nll(a.type, batch.arg_type[bi, ji], step)
                      + _nll(a.start, batch.arg_start[bi, ji], span)
                      + _nll(a.end, batch.arg_end[bi, ji], span)) / step.sum()
        else:
            loss_a = h.sum() * 0.0
        return {"loss": loss_t + loss_a + loss_g, "task": loss_t.detach(), "argument": loss_a.detach(),
                "grounding": loss_g.detach()}

    # -- inference ---------------------------------------------------------------------------------------
    @torch.no_grad()
    def parse(self, batch: Batch) -> list[dict]:
        """Greedy decoding; per example {"tasks": [(start, end, type, [(start, end, type), ...])], "tags": [...]}."""
        h, ground = self.encode(batch)
        mask, lengths = batch.word_mask, batch.lengths
        t = self.decode_tasks(h, mask, lengths, self.cfg.max_tasks, greedy=True)
        B, Tn, N = t.start.shape
        t_type = t.type.argmax(-1)  # (B,Tn)
        t_alive = (t_type != 0).long().cumprod(-1).bool()  # steps before the first EOS
        t_s, t_e = best_spans(t.start.flatten(0, 1), t.end.flatten(0, 1), mask.repeat_interleave(Tn, 0))
        t_s, t_e = t_s.view(B, Tn), t_e.view(B, Tn)

        bi, ji = t_alive.nonzero(as_tuple=True)
        args: list[list] = [[] for _ in range(bi.numel())]
        if bi.numel():
            a = self.decode_arguments(self.argument_states(h, ground)[bi], mask[bi], lengths[bi.cpu()],
                                      t.hidden[bi, ji], self.cfg.max_arguments, greedy=True)
            M, An, _ = a.start.shape
            a_type = a.type.argmax(-1)
            a_alive = (a_type != 0).long().cumprod(-1).bool()
            a_s, a_e = best_spans(a.start.flatten(0, 1), a.end.flatten(0, 1), mask[bi].repeat_interleave(An, 0))
            a_s, a_e = a_s.view(M, An).tolist(), a_e.view(M, An).tolist()
            a_type, a_alive = a_type.tolist(), a_alive.tolist()
            args = [[(a_s[m][k], a_e[m][k], a_type[m][k]) for k in range(An) if a_alive[m][k]] for m in range(M)]

        # Assembling Python results (not part of the batched computation).
        tags = ground.argmax(-1).tolist()
        out = [{"tasks": [], "tags": tags[b][: int(lengths[b])]} for b in range(B)]
        t_s, t_e, t_type = t_s.tolist(), t_e.tolist(), t_type.tolist()
        for m, (b, j) in enumerate(zip(bi.tolist(), ji.tolist())):
            out[b]["tasks"].append((t_s[b][j], t_e[b][j], t_type[b][j], args[m]))
        return out
