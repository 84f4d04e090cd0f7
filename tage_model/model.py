"""The tagE model (Sarkar et al., EMNLP 2023 Findings, "Proposed Framework"), in one file.

    words ──encoder──> h (B,N,H) ──FFN──> grounding BIO tags g (B,N,K)  (+ lexicon prior: model.lexicon)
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
from functools import partial

import torch
import torch.nn.functional as F
from torch import nn

from .config import ModelConfig
from .data import Batch, Labels
from .lexicon import ClassLexicon

NEG = -1e9  # masked score: exp() is 0, and 0 * NEG stays finite (unlike -inf)


class Encoder(nn.Module):
    """A BERT-family model; word vectors are pooled from sub-words by the batch's pooling matrix.

    A batch of instructions of mixed lengths is half padding (release train and dev, random batches of 16: 54% of
    the sub-words are real), and the encoder's matrix products cost the same for a padded sub-word as for a real
    one. So a BERT encoder packs the instructions into as few rows of the batch's length as they fill, each
    attending only within itself, with its own positions (:func:`pack_rows`): the same outputs (to float rounding,
    tests/test_model.py) from two thirds of the rows (0.66 there). Other model types (RoBERTa counts positions
    from its padding id, DistilBERT takes no position ids) run padded, as do batches with little padding.
    """

    pack = True  # a switch for benchmarks/bench_train_step.py; the outputs do not depend on it

    def __init__(self, bert: nn.Module):
        super().__init__()
        self.bert = bert
        self.dim = bert.config.hidden_size
        self.packable = bert.config.model_type == "bert"

    def forward(self, input_ids, attention_mask, pool):
        real = attention_mask.bool()
        if self.pack and self.packable and real.sum() < 0.8 * real.numel():
            sub = self._packed(input_ids, real)
        else:
            sub = self.bert(input_ids=input_ids, attention_mask=attention_mask).last_hidden_state  # (B,S,H)
        return torch.bmm(pool, sub.float())  # an encoder run in bfloat16 (inference) hands on float32  # (B,N,S) @ (B,S,H) -> (B,N,H)

    def _packed(self, input_ids, real):
        B, S = input_ids.shape
        rows, where, position, attend = pack_rows(real)
        ids = input_ids.new_zeros(rows, S).index_put_(where, input_ids[real])
        positions = input_ids.new_zeros(rows, S).index_put_(where, position)
        out = self.bert(input_ids=ids, attention_mask=attend[:, None], position_ids=positions).last_hidden_state
        return out.new_zeros(B, S, out.size(-1)).index_put_(real.nonzero(as_tuple=True), out[where])  # (B,S,H)


def pack_rows(real):
    """Where each real sub-word of a padded batch goes when the instructions are packed into rows of its length.

    real (B,S) bool -> the number of rows R; (row, column) of every real sub-word in ``real``'s row-major order;
    its position within its instruction (one per real sub-word); and the (R,S,S) mask of who attends to whom (an
    instruction to itself; an unused slot to itself only, so that no softmax row is empty). First fit,
    longest first: fewest rows for the short instructions of one batch, in B steps of plain Python.
    """
    B, S = real.shape
    lengths = real.sum(1).tolist()
    free: list[int] = []  # room left in each row
    row, offset = [0] * B, [0] * B
    for b in sorted(range(B), key=lambda b: -lengths[b]):
        r = next((r for r, room in enumerate(free) if room >= lengths[b]), len(free))
        if r == len(free):
            free.append(S)
        row[b], offset[b] = r, S - free[r]
        free[r] -= lengths[b]
    position = (real.cumsum(1) - 1)[real]  # (T,): 0.. within each instruction
    owner = real.nonzero(as_tuple=True)[0]  # (T,): its instruction
    where = (torch.tensor(row, device=real.device)[owner], torch.tensor(offset, device=real.device)[owner] + position)
    seg = torch.full((len(free), S), -1, dtype=torch.long, device=real.device).index_put_(where, owner)  # (R,S)
    attend = (seg[:, :, None] == seg[:, None, :]) & (seg[:, :, None] >= 0)
    attend |= torch.eye(S, dtype=torch.bool, device=real.device)
    return len(free), where, position, attend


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


class BiLSTM(nn.Module):
    """A one-layer bidirectional LSTM over [token states; one vector per row], for the span detectors.

    The token states are the same at every decoding step; only the decoder hidden vector changes. So the
    token part of the input gates is computed once per decoding (:meth:`prepare`), and each step adds the
    vector's part and runs the recurrences of both directions together, one batched matrix product per word.
    This is the arithmetic of nn.LSTM over a packed sequence (tests/test_model.py checks it against nn.LSTM),
    about twice as fast in isolation on our CPU (the whole parser: 1.3x batched): nn.LSTM would redo the
    whole input projection at every decoding step and run the two directions one after the other.
    Gate order (i, f, o, g); index 0 forward, 1 backward; c below is ``size``.
    """

    def __init__(self, token_dim: int, vector_dim: int, size: int):
        super().__init__()
        self.size = size
        bound = size ** -0.5  # nn.LSTM's initialisation
        self.w_token = nn.Parameter(torch.empty(2 * 4 * size, token_dim).uniform_(-bound, bound))
        self.w_vector = nn.Parameter(torch.empty(2 * 4 * size, vector_dim).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(2 * 4 * size).uniform_(-bound, bound))
        self.w_hidden = nn.Parameter(torch.empty(2, size, 4 * size).uniform_(-bound, bound))

    def prepare(self, states, mask) -> "PreparedStates":
        # states (X,N,I); mask (X,N)
        X, N, _ = states.shape
        gates = F.linear(states, self.w_token, self.bias).view(X, N, 2, 4 * self.size)  # token part + bias
        # The backward direction reads each row from its own last word: reverse the real words of each row
        # (padding stays at the end), run it forwards, and reverse its outputs back the same way.
        t = torch.arange(N, device=states.device)[None, :]
        n = mask.sum(1, keepdim=True)
        reverse = torch.where(t < n, n - 1 - t, t)  # (X,N), its own inverse
        backward = gates[:, :, 1].gather(1, reverse[:, :, None].expand(X, N, 4 * self.size))
        gates = torch.stack([gates[:, :, 0], backward]).permute(2, 0, 1, 3).contiguous()  # (N,2,X,4c)
        return PreparedStates(states, mask, gates, reverse)

    def forward(self, prep: "PreparedStates", vector):
        # vector (X,V) -> outputs (X,N,2c), zero at padding (as pad_packed_sequence leaves them)
        N, _, X, G = prep.gates.shape
        size = self.size
        x = prep.gates + F.linear(vector, self.w_vector).view(X, 2, G).transpose(0, 1)  # (N,2,X,4c)
        h = x.new_zeros(2, X, size)
        c = x.new_zeros(2, X, size)
        outs = []
        # unbind, not x[step]: the backward of one indexed slice is a zero tensor the size of x (N of them per
        # call, quadratic in the words: 23% of a training step), while unbind's backward stacks the N slices once.
        for x_step in x.unbind(0):
            g = torch.baddbmm(x_step, h, self.w_hidden)  # (2,X,4c)
            i, f, o = torch.sigmoid(g[..., : 3 * size]).chunk(3, dim=-1)
            c = torch.addcmul(f * c, i, torch.tanh(g[..., 3 * size:]))
            h = o * torch.tanh(c)
            outs.append(h)
        out = torch.stack(outs, dim=2)  # (2,X,N,c)
        backward = out[1].gather(1, prep.reverse[:, :, None].expand(X, N, size))
        return torch.cat([out[0], backward], dim=-1) * prep.mask[:, :, None]


@dataclass
class PreparedStates:
    """The token states of one decoding, with their part of the BiLSTM's input gates computed."""

    states: torch.Tensor  # (X,N,I)
    mask: torch.Tensor  # (X,N)
    gates: torch.Tensor  # (N,2,X,4c); the backward direction's rows reversed
    reverse: torch.Tensor  # (X,N): the row-wise reversal of the real words

    def rows(self, index) -> "PreparedStates":
        """The same for the rows ``index`` (e.g. each task's instruction), without recomputing anything."""
        return PreparedStates(self.states[index], self.mask[index], self.gates[:, :, index], self.reverse[index])


class SpanDetector(nn.Module):
    """BiLSTM over [token states; decoder hidden] -> log p(start), log p(end), type, and the span's vector."""

    def __init__(self, in_dim: int, hidden: int, n_types: int, type_dim: int, dropout: float):
        super().__init__()
        self.lstm = BiLSTM(in_dim, hidden, hidden // 2)
        width = 2 * (hidden // 2)
        self.boundaries = nn.Linear(width, 2)  # start and end scores
        self.classify = nn.Linear(2 * width + hidden, n_types)
        self.type_embedding = nn.Embedding(n_types, type_dim)
        self.dropout = nn.Dropout(dropout)
        self.out_dim = 2 * width + type_dim

    def prepare(self, states, mask) -> PreparedStates:
        return self.lstm.prepare(states, mask)

    def forward(self, prep: PreparedStates, hidden):
        # prep: the token states of X rows, from prepare(); hidden (X,D)
        mask = prep.mask
        out = self.dropout(self.lstm(prep, hidden))  # (X,N,W)
        scores = self.boundaries(out).transpose(1, 2).masked_fill(~mask[:, None, :], NEG)  # (X,2,N)
        boundaries = F.log_softmax(scores, dim=-1)  # (X,2,N): log p(start), log p(end)
        # Span vector from the normalised scores (Nayak & Ng 2020): expected start and end states.
        u = torch.bmm(boundaries.exp(), out).flatten(1)  # (X,2,W) -> (X,2W)
        start, end = boundaries.unbind(1)  # (X,N) each
        type_logp = F.log_softmax(self.classify(torch.cat([u, hidden], dim=-1)), dim=-1)  # (X,C)
        type_vec = type_logp.exp() @ self.type_embedding.weight  # (X,E): soft type embedding
        return start, end, type_logp, torch.cat([u, type_vec], dim=-1)  # ..., (X,2W+E)


class SharedSpanDetector(SpanDetector):
    """A cheaper span detector (``model.span_detector = "shared"``, not the paper's): the BiLSTM reads the token
    states once per decoding, and each step scores start and end with additive attention of its hidden vector
    over those outputs. The paper's detector reruns its BiLSTM at every step, with the hidden vector in its
    input, which costs one recurrence over the words per task and per argument (about ten operations a word).
    Its outputs, span vector and type are those of SpanDetector; only the start and end scores change."""

    def __init__(self, in_dim: int, hidden: int, n_types: int, type_dim: int, dropout: float, attention: int):
        super().__init__(in_dim, hidden, n_types, type_dim, dropout)  # classify, type embedding, dropout
        width = 2 * (hidden // 2)
        self.lstm = BiLSTM(in_dim, 0, hidden // 2)  # replaces the parent's: no per-step vector
        self.key = nn.Linear(width, 2 * attention, bias=False)  # start and end keys of every token
        self.query = nn.Linear(hidden, 2 * attention)
        self.boundaries = nn.Linear(attention, 1)  # shared by start and end: a score from each key + query
        self.attention = attention

    def prepare(self, states, mask) -> "SharedStates":
        X = states.size(0)
        out = self.dropout(self.lstm(self.lstm.prepare(states, mask), states.new_zeros(X, 0)))  # (X,N,W)
        keys = self.key(out).view(X, -1, 2, self.attention).transpose(1, 2)  # (X,2,N,a)
        return SharedStates(states, mask, out, keys)

    def forward(self, prep: "SharedStates", hidden):
        X = hidden.size(0)
        query = self.query(hidden).view(X, 2, 1, self.attention)  # (X,2,1,a)
        scores = self.boundaries(torch.tanh(prep.keys + query)).squeeze(-1)  # (X,2,N)
        boundaries = F.log_softmax(scores.masked_fill(~prep.mask[:, None, :], NEG), dim=-1)
        u = torch.bmm(boundaries.exp(), prep.out).flatten(1)  # (X,2W)
        start, end = boundaries.unbind(1)
        type_logp = F.log_softmax(self.classify(torch.cat([u, hidden], dim=-1)), dim=-1)
        type_vec = type_logp.exp() @ self.type_embedding.weight
        return start, end, type_logp, torch.cat([u, type_vec], dim=-1)


@dataclass
class SharedStates:
    """The token states of one decoding (read by the attention), with the shared detector's BiLSTM outputs and keys."""

    states: torch.Tensor  # (X,N,I)
    mask: torch.Tensor  # (X,N)
    out: torch.Tensor  # (X,N,W)
    keys: torch.Tensor  # (X,2,N,a)

    def rows(self, index) -> "SharedStates":
        return SharedStates(self.states[index], self.mask[index], self.out[index], self.keys[index])


@dataclass
class Steps:
    """Per-step outputs of one decoder: log-probabilities and hidden states."""

    start: torch.Tensor  # (X,S,N)
    end: torch.Tensor  # (X,S,N)
    type: torch.Tensor  # (X,S,C)
    hidden: torch.Tensor  # (X,S,D)


@dataclass
class DecoderRows:
    """What each row of a decoder reads at every step (a task decoder's row is an instruction, an argument
    decoder's a task): the prepared token states, the attention keys, and for arguments the task's hidden."""

    prep: PreparedStates
    keys: torch.Tensor  # (X,N,att)
    task_hidden: torch.Tensor | None = None  # (X,D)

    def select(self, keep) -> "DecoderRows":
        return DecoderRows(self.prep.rows(keep), self.keys[keep],
                           None if self.task_hidden is None else self.task_hidden[keep])


def decode(step, rows: DecoderRows, carry: tuple, steps: int, greedy: bool) -> Steps:
    """Run ``step(rows, carry) -> (carry, (start, end, type_logp, hidden))`` up to ``steps`` times.

    Greedy decoding stops once every row has chosen EOS (type 0), and a row that has leaves the batch: its
    later steps are never read (a row's tasks or arguments are the steps before its first EOS), and rows do not
    interact, so the others compute exactly what they would with it. In a batch of 64 instructions most are
    done a step or more before the longest one. The steps a row skipped read as EOS with zero scores."""
    X = rows.keys.size(0)
    live = None  # the rows still decoding, as indices into the X rows; None: all of them
    outs = []  # per step: (live, start, end, type_logp, hidden)
    for _ in range(steps):
        carry, out = step(rows, carry)
        outs.append((live, *out))
        if greedy:
            going = out[2].argmax(-1) != 0  # (X',): not EOS
            if not bool(going.any()):
                break
            if not bool(going.all()):
                keep = going.nonzero().squeeze(1)
                live = keep if live is None else live[keep]
                rows, carry = rows.select(keep), tuple(c[keep] for c in carry)
    if all(o[0] is None for o in outs):
        return Steps(*(torch.stack(parts, dim=1) for parts in zip(*(o[1:] for o in outs))))
    _, start, end, type_logp, hidden = outs[0]  # the first step has every row: it gives the shapes
    S = len(outs)
    full = Steps(start.new_zeros(X, S, start.size(-1)), end.new_zeros(X, S, end.size(-1)),
                 type_logp.new_full((X, S, type_logp.size(-1)), NEG), hidden.new_zeros(X, S, hidden.size(-1)))
    full.type[:, :, 0] = 0.0  # log p(EOS) = 0 where a row no longer decodes
    for s, (index, *parts) in enumerate(outs):
        for whole, part in zip((full.start, full.end, full.type, full.hidden), parts):
            if index is None:
                whole[:, s] = part
            else:
                whole[index, s] = part
    return full


def best_spans(start, end, mask):
    """Greedy span choice: start <= end maximising p(start) p(end). start, end (X,N) log-probs; mask (X,N)."""
    X, N = start.shape
    score = start[:, :, None] + end[:, None, :]  # (X,N,N): log p(s) + log p(e)
    ok = torch.ones(N, N, dtype=torch.bool, device=start.device).triu()[None] & mask[:, :, None] & mask[:, None, :]
    flat = score.masked_fill(~ok, 4 * NEG).flatten(1).argmax(-1)  # (X,)
    return flat // N, flat % N


def bio_tags(logits, mask):
    """The most probable *valid* BIO sequence of each row (``I-x`` only after ``B-x`` or ``I-x``). logits (B,N,K),
    tags in Vocabulary.tags' layout (``O``, then ``B-c``, ``I-c`` for each class c); mask (B,N) -> (B,N).

    Where the tag-by-tag argmax is valid (almost always) it is that optimum; only the other rows are decoded
    again, by Viterbi over the allowed transitions. Those are sparse: an ``O`` or ``B-`` may follow any tag (the
    best previous score, shared), an ``I-c`` only its own ``B-c`` or ``I-c``, so a word costs O(K), not O(K^2).
    On the release test this adds 0.001-0.003 to F1 with grounding, over argmax with stray ``I-`` made ``B-``."""
    tags = logits.argmax(-1)  # (B,N)
    inside = (tags > 0) & (tags % 2 == 0)
    before = F.pad(tags[:, :-1], (1, 0))  # the tag before each word (O before the first)
    bad = (inside & ((before - 1) // 2 != (tags - 1) // 2) & mask).any(-1)  # (B,): an I-c not after B-c / I-c
    if not bool(bad.any()):
        return tags
    rows = bad.nonzero().squeeze(1)
    tags[rows] = _viterbi(F.log_softmax(logits[rows].float(), -1), mask[rows])
    return tags


def _viterbi(logp, mask):
    X, N, K = logp.shape
    C = (K - 1) // 2
    i_from = 1 + 2 * torch.arange(C, device=logp.device)  # each I-c's B-c; +1 for itself
    score = logp[:, 0].clone()
    score[:, 2::2] = NEG  # no I- first
    back = []
    for t in range(1, N):
        best, arg = score.max(-1)  # (X,): the best previous tag, for O and every B-
        pair_best, pair_arg = score[:, 1:].view(X, C, 2).max(-1)  # (X,C): B-c or I-c before an I-c
        new = best[:, None] + logp[:, t]
        new[:, 2::2] = pair_best + logp[:, t, 2::2]
        pointer = arg[:, None].expand(X, K).clone()
        pointer[:, 2::2] = i_from + pair_arg
        real = mask[:, t, None]
        score = torch.where(real, new, score)  # past a row's last word its score stays, and points to itself
        back.append(torch.where(real, pointer, torch.arange(K, device=logp.device).expand(X, K)))
    last = score.argmax(-1)  # (X,)
    path = [last]
    for pointer in reversed(back):
        last = pointer.gather(1, last[:, None]).squeeze(1)
        path.append(last)
    return torch.stack(path[::-1], dim=1)  # (X,N)


def _nll(logp, target, keep):
    """Sum of -log p(target) over the kept positions. logp (..., C), target (...), keep (...) bool."""
    picked = logp.gather(-1, target.unsqueeze(-1)).squeeze(-1)
    return -torch.where(keep, picked, torch.zeros_like(picked)).sum()


# The lexicon prior's bias is LEXICON_SCALE x its parameter: the heads' rate (1e-3 an Adam step) moves the bias by
# about 1 over a whole run, too little against logits of ~10; scaled, it can go anywhere from 0 to ~10.
LEXICON_SCALE = 10.0


class TagE(nn.Module):
    def __init__(self, cfg: ModelConfig, bert: nn.Module, labels: Labels, lexicon: ClassLexicon | None = None):
        super().__init__()
        self.cfg, self.labels, self.lexicon = cfg, labels, lexicon
        H, D, K = bert.config.hidden_size, cfg.hidden, len(labels.tags)
        self.encoder = Encoder(bert)
        self.dropout = nn.Dropout(cfg.dropout)
        self.grounding = nn.Linear(H, K)
        if lexicon is not None:
            # One bias for a name's first word (B- tags) and one for the rest (I-), the same for every class.
            self.lexicon_bias = nn.Parameter(torch.full((2,), 2.0 / LEXICON_SCALE))
            inside = torch.tensor([t.startswith("I-") for t in labels.tags])
            self.register_buffer("lexicon_inside", inside, persistent=False)
        arg_in = H + (K if cfg.grounding_feeds_arguments else 0)
        spans = SpanDetector if cfg.span_detector == "per_step" else partial(SharedSpanDetector, attention=cfg.attention)
        self.task_spans = spans(H, D, len(labels.task_types), cfg.type_dim, cfg.dropout)
        self.task_attention = Attention(H, D, cfg.attention)
        self.task_cell = nn.LSTMCell(H + self.task_spans.out_dim, D)
        self.arg_spans = spans(arg_in, D, len(labels.argument_types), cfg.type_dim, cfg.dropout)
        self.arg_attention = Attention(arg_in, 2 * D, cfg.attention)  # query: [argument state; task hidden]
        self.arg_cell = nn.LSTMCell(D + arg_in + self.arg_spans.out_dim, D)

    # -- the three parts ---------------------------------------------------------------------------------
    def encode(self, batch: Batch):
        h = self.dropout(self.encoder(batch.input_ids, batch.attention_mask, batch.pool))  # (B,N,H)
        ground = self.grounding(h)  # (B,N,K) grounding logits
        if self.lexicon is not None:
            at = self.lexicon.tag_positions([e.tokens for e in batch.examples], self.labels.tags).to(h.device)  # (X,3)
            bias = LEXICON_SCALE * self.lexicon_bias[self.lexicon_inside[at[:, 2]].long()]  # (X,): B- or I- bias
            ground = ground.index_put(tuple(at.T), bias.to(ground.dtype), accumulate=True)
        return h, ground

    def argument_states(self, h, ground_logits):
        if not self.cfg.grounding_feeds_arguments:
            return h
        return torch.cat([h, F.softmax(ground_logits, dim=-1)], dim=-1)  # (B,N,H+K)

    def decode_tasks(self, h, mask, steps: int, greedy: bool = False) -> Steps:
        B, D = h.size(0), self.cfg.hidden
        rows = DecoderRows(self.task_spans.prepare(h, mask), self.task_attention.key(h))  # keys (B,N,att)
        carry = (h.new_zeros(B, D), h.new_zeros(B, D), h.new_zeros(B, self.task_spans.out_dim))  # Σ b_j: b_0 = 0

        def step(rows: DecoderRows, carry):
            hidden, cell, previous = carry
            context = self.task_attention(hidden, rows.keys, rows.prep.states, rows.prep.mask)  # (X,H)
            hidden, cell = self.task_cell(torch.cat([context, previous], dim=-1), (hidden, cell))  # (X,D) x2
            start, end, type_logp, vec = self.task_spans(rows.prep, hidden)
            return (hidden, cell, previous + vec), (start, end, type_logp, hidden)

        return decode(step, rows, carry, steps, greedy)

    def decode_arguments(self, states, mask, rows, task_hidden, steps: int, greedy: bool = False) -> Steps:
        # states (B,N,I): token states of the instructions; rows (M,): each task's instruction; task_hidden (M,D)
        M, D = rows.numel(), self.cfg.hidden
        # Per instruction, not per task: the projections are shared by all tasks of one instruction.
        decoder_rows = DecoderRows(self.arg_spans.prepare(states, mask).rows(rows),
                                   self.arg_attention.key(states)[rows], task_hidden)  # keys (M,N,att)
        carry = (states.new_zeros(M, D), states.new_zeros(M, D), states.new_zeros(M, self.arg_spans.out_dim))

        def step(rows: DecoderRows, carry):
            hidden, cell, previous = carry  # previous: Σ c_jk so far
            context = self.arg_attention(torch.cat([hidden, rows.task_hidden], dim=-1), rows.keys,
                                         rows.prep.states, rows.prep.mask)
            hidden, cell = self.arg_cell(torch.cat([rows.task_hidden, context, previous], dim=-1), (hidden, cell))
            start, end, type_logp, vec = self.arg_spans(rows.prep, hidden)
            return (hidden, cell, previous + vec), (start, end, type_logp, hidden)

        return decode(step, decoder_rows, carry, steps, greedy)

    # -- training ----------------------------------------------------------------------------------------
    def forward(self, batch: Batch) -> dict[str, torch.Tensor]:
        """The joint loss: task + argument + grounding NLL, each a mean over its real steps / words."""
        h, ground = self.encode(batch)
        mask = batch.word_mask
        loss_g = _nll(F.log_softmax(ground, -1), batch.tags, batch.tag_mask) / batch.tag_mask.sum().clamp(min=1)

        T, A = batch.task_start.size(1), batch.arg_start.size(2)
        t = self.decode_tasks(h, mask, T)
        loss_t = (_nll(t.type, batch.task_type, batch.task_step)
                  + _nll(t.start, batch.task_start, batch.task_span)
                  + _nll(t.end, batch.task_end, batch.task_span)) / batch.task_step.sum()

        bi, ji = batch.task_span.nonzero(as_tuple=True)  # the M real tasks of the batch
        if bi.numel():
            a = self.decode_arguments(self.argument_states(h, ground), mask, bi, t.hidden[bi, ji], A)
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
    def parse(self, batch: Batch, distributions: bool = False):
        """Greedy decoding; per example {"tasks": [(start, end, type, [(start, end, type), ...])], "tags": [...]}.

        With ``distributions``, also the :class:`Distributions` the choices were made from (for confidence
        scores), and each example's dict says which of their rows its tasks and arguments are
        (``task_rows``: one per task; ``argument_rows``: one list per task)."""
        h, ground = self.encode(batch)
        mask = batch.word_mask
        t = self.decode_tasks(h, mask, self.cfg.max_tasks, greedy=True)
        B, Tn, N = t.start.shape
        t_type = t.type.argmax(-1)  # (B,Tn)
        t_alive = (t_type != 0).long().cumprod(-1).bool()  # steps before the first EOS
        t_s, t_e = best_spans(t.start.flatten(0, 1), t.end.flatten(0, 1), mask.repeat_interleave(Tn, 0))
        t_s, t_e = t_s.view(B, Tn), t_e.view(B, Tn)

        bi, ji = t_alive.nonzero(as_tuple=True)
        if distributions:
            task_choices = SpanChoices(t.start[bi, ji], t.end[bi, ji], t.type[bi, ji],
                                       torch.stack([t_s[bi, ji], t_e[bi, ji], t_type[bi, ji]], -1), bi)
        args: list[list] = [[] for _ in range(bi.numel())]
        arg_rows: list[list[int]] = [[] for _ in range(bi.numel())]
        arg_choices = SpanChoices.empty(N, len(self.labels.argument_types), h)
        if bi.numel():
            a = self.decode_arguments(self.argument_states(h, ground), mask, bi, t.hidden[bi, ji],
                                      self.cfg.max_arguments, greedy=True)
            M, An, _ = a.start.shape
            a_type = a.type.argmax(-1)
            a_alive = (a_type != 0).long().cumprod(-1).bool()
            a_s, a_e = best_spans(a.start.flatten(0, 1), a.end.flatten(0, 1), mask[bi].repeat_interleave(An, 0))
            a_s, a_e = a_s.view(M, An), a_e.view(M, An)
            if distributions:
                mi, ki = a_alive.nonzero(as_tuple=True)  # row-major: the order of ``args`` below
                arg_choices = SpanChoices(a.start[mi, ki], a.end[mi, ki], a.type[mi, ki],
                                          torch.stack([a_s[mi, ki], a_e[mi, ki], a_type[mi, ki]], -1), mi)
                for row, m in enumerate(mi.tolist()):
                    arg_rows[m].append(row)
            a_s, a_e = a_s.tolist(), a_e.tolist()
            a_type, a_alive = a_type.tolist(), a_alive.tolist()
            args = [[(a_s[m][k], a_e[m][k], a_type[m][k]) for k in range(An) if a_alive[m][k]] for m in range(M)]

        # Assembling Python results (not part of the batched computation).
        tags = bio_tags(ground, mask).tolist()
        out = [{"tasks": [], "tags": tags[b][: int(batch.lengths[b])]} for b in range(B)]
        if distributions:
            for o in out:
                o["task_rows"], o["argument_rows"] = [], []
        t_s, t_e, t_type = t_s.tolist(), t_e.tolist(), t_type.tolist()
        for m, (b, j) in enumerate(zip(bi.tolist(), ji.tolist())):
            out[b]["tasks"].append((t_s[b][j], t_e[b][j], t_type[b][j], args[m]))
            if distributions:
                out[b]["task_rows"].append(m)
                out[b]["argument_rows"].append(arg_rows[m])
        if not distributions:
            return out
        return out, Distributions(task_choices, arg_choices, ground, mask)


@dataclass
class SpanChoices:
    """The distributions behind M chosen spans (tasks or arguments), one row each."""

    start: torch.Tensor  # (M,N) log p(start)
    end: torch.Tensor  # (M,N) log p(end)
    type: torch.Tensor  # (M,C) log p(type)
    chosen: torch.Tensor  # (M,3) the chosen start, end and type
    owner: torch.Tensor  # (M,) tasks: the example; arguments: the row of their task

    def cpu(self) -> "SpanChoices":
        return SpanChoices(*(x.cpu() for x in (self.start, self.end, self.type, self.chosen, self.owner)))

    @classmethod
    def empty(cls, n_words: int, n_types: int, like: torch.Tensor) -> "SpanChoices":
        z = like.new_zeros
        return cls(z(0, n_words), z(0, n_words), z(0, n_types), z(0, 3, dtype=torch.long), z(0, dtype=torch.long))


@dataclass
class Distributions:
    """What one batch's choices were made from: the span choices and the grounding logits (B,N,K)."""

    tasks: SpanChoices
    arguments: SpanChoices
    grounding: torch.Tensor
    word_mask: torch.Tensor  # (B,N)
