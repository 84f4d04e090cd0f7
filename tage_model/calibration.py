"""Confidence scores of the model's elements, and their calibration by temperature scaling.

Every element the model predicts gets a score from its own probabilities:

* a **task**: p(start) · p(end) · p(type) of its decoding step;
* an **argument**: the same of its own step, times its task's score, so it reads as "this argument is right in
  its task" (the paper's metric counts an argument only inside a matched task);
* a **grounding chunk**: the product of its tokens' tag probabilities.

Each kind has a temperature T that divides the log-probabilities before they are normalised again
(``softmax(log p / T)``: T > 1 softens overconfident distributions, T < 1 sharpens). The three are fitted on a
dev split (:func:`fit`) by minimising the log loss of the scores against whether each element is right: a task
when a gold task has its span and type, an argument when moreover that gold task has an argument of its span
and type, a chunk when the gold grounding layer has exactly that chunk. They are stored beside the weights as
``calibration.json``; a model without one scores with T = 1 (and says ``calibrated: false``).

The expected calibration error (:func:`ece`) is the share-weighted gap between mean score and accuracy over 15
equal-width score bins.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
import torch.nn.functional as F

from tage_data.errors import InputError

from .model import NEG, Distributions, SpanChoices

CALIBRATION_FILE = "calibration.json"
FORMAT = "tage-calibration/1"
KINDS = ("task", "argument", "grounding")


@dataclass(frozen=True)
class Temperatures:
    task: float = 1.0
    argument: float = 1.0
    grounding: float = 1.0


# -- scores of one batch ---------------------------------------------------------------------------------------
def log_confidence(choices: SpanChoices, temperature: float) -> torch.Tensor:
    """(M,) log of p(start) p(end) p(type) of each chosen span, each distribution at ``temperature``."""
    c = choices.chosen
    parts = [F.log_softmax(dist / temperature, -1).gather(1, c[:, i: i + 1]).squeeze(1)
             for i, dist in enumerate((choices.start, choices.end, choices.type))]
    return parts[0] + parts[1] + parts[2]


def token_log_probs(logits: torch.Tensor, temperature: float) -> torch.Tensor:
    """(..., K) log-probabilities of the grounding tags at ``temperature``."""
    return F.log_softmax(logits.float() / temperature, -1)


@dataclass
class BatchScores:
    """Log-confidences of a batch's rows: tasks (Mt,), arguments (Ma,) (their task's included), token tags (B,N,K)."""

    task: torch.Tensor
    argument: torch.Tensor
    tokens: torch.Tensor


def batch_scores(d: Distributions, t: Temperatures) -> BatchScores:
    task = log_confidence(d.tasks, t.task)
    argument = log_confidence(d.arguments, t.argument) + task[d.arguments.owner]
    return BatchScores(task, argument, token_log_probs(d.grounding, t.grounding))


# -- the elements a parse shows ------------------------------------------------------------------------------
def unique_arguments(args: list[tuple], rows: list[int] | None = None) -> list[tuple]:
    """A task's predicted arguments without repeats (the same span and type twice says nothing new), each with
    its row in the batch's argument choices when ``rows`` is given: ``[(start, end, type, row), ...]``."""
    seen, out = set(), []
    for k, a in enumerate(args):
        if a not in seen:
            seen.add(a)
            out.append((*a, rows[k] if rows is not None else None))
    return out


# -- calibration data ----------------------------------------------------------------------------------------
@dataclass
class Observations:
    """Per kind, what the scores are computed from and whether each element is right (for fitting and ECE)."""

    tasks: list[SpanChoices] = field(default_factory=list)
    task_correct: list[bool] = field(default_factory=list)
    arguments: list[SpanChoices] = field(default_factory=list)
    argument_owner: list[int] = field(default_factory=list)  # row of its task among all observed tasks
    argument_correct: list[bool] = field(default_factory=list)
    token_logits: list[torch.Tensor] = field(default_factory=list)  # (R,K) one row per chunk token
    token_tags: list[int] = field(default_factory=list)
    token_chunk: list[int] = field(default_factory=list)
    chunk_correct: list[bool] = field(default_factory=list)
    instructions: int = 0

    def counts(self) -> dict[str, int]:
        return {"task": len(self.task_correct), "argument": len(self.argument_correct), "grounding": len(self.chunk_correct)}


def _pad(parts: list[torch.Tensor], width: int) -> torch.Tensor:
    return torch.cat([F.pad(p, (0, width - p.size(1)), value=NEG) for p in parts]) if parts else torch.zeros(0, width)


def _cat(choices: list[SpanChoices], n_types: int) -> SpanChoices:
    width = max([c.start.size(1) for c in choices] or [1])
    if not choices:
        return SpanChoices(torch.zeros(0, 1), torch.zeros(0, 1), torch.zeros(0, n_types),
                           torch.zeros(0, 3, dtype=torch.long), torch.zeros(0, dtype=torch.long))
    return SpanChoices(_pad([c.start for c in choices], width), _pad([c.end for c in choices], width),
                       torch.cat([c.type for c in choices]), torch.cat([c.chosen for c in choices]),
                       torch.cat([c.owner for c in choices]))


@dataclass
class Stacked:
    """:class:`Observations` as tensors."""

    tasks: SpanChoices
    task_correct: torch.Tensor
    arguments: SpanChoices
    argument_owner: torch.Tensor
    argument_correct: torch.Tensor
    token_logits: torch.Tensor
    token_tags: torch.Tensor
    token_chunk: torch.Tensor
    chunk_correct: torch.Tensor

    @classmethod
    def of(cls, o: Observations, n_task_types: int, n_argument_types: int, n_tags: int) -> "Stacked":
        def flags(x):
            return torch.tensor(x, dtype=torch.bool)

        logits = torch.cat(o.token_logits) if o.token_logits else torch.zeros(0, n_tags)
        return cls(_cat(o.tasks, n_task_types), flags(o.task_correct), _cat(o.arguments, n_argument_types),
                   torch.tensor(o.argument_owner, dtype=torch.long), flags(o.argument_correct),
                   logits, torch.tensor(o.token_tags, dtype=torch.long), torch.tensor(o.token_chunk, dtype=torch.long),
                   flags(o.chunk_correct))

    def task_scores(self, t: float) -> torch.Tensor:
        return log_confidence(self.tasks, t).exp()

    def argument_scores(self, t: float, task_t: float) -> torch.Tensor:
        own = log_confidence(self.arguments, t)
        return (own + log_confidence(self.tasks, task_t)[self.argument_owner]).exp()

    def chunk_scores(self, t: float) -> torch.Tensor:
        picked = token_log_probs(self.token_logits, t).gather(1, self.token_tags[:, None]).squeeze(1)
        out = torch.zeros(len(self.chunk_correct)).index_add_(0, self.token_chunk, picked)
        return out.exp()

    def scores(self, temps: Temperatures) -> dict[str, torch.Tensor]:
        return {"task": self.task_scores(temps.task), "argument": self.argument_scores(temps.argument, temps.task),
                "grounding": self.chunk_scores(temps.grounding)}

    def correct(self) -> dict[str, torch.Tensor]:
        return {"task": self.task_correct, "argument": self.argument_correct, "grounding": self.chunk_correct}


def observe(parser, gold) -> Observations:
    """Parse the texts of ``gold`` (instructions) with ``parser`` and record, for every element shown, what its
    score is computed from and whether it is right (see the module's docstring)."""
    from tage_data.grounding import chunks

    from .predict import repair_bio

    labels = parser.labels
    tag_index = {t: i for i, t in enumerate(labels.tags)}
    obs = Observations(instructions=len(gold))
    texts, ids = [" ".join(g.tokens) for g in gold], [g.id for g in gold]
    for idx, examples in parser.batches(texts, ids):
        preds, d = parser.parse_batch(examples, distributions=True)
        d = Distributions(d.tasks.cpu(), d.arguments.cpu(), d.grounding.cpu(), d.word_mask.cpu())  # fitted on the CPU
        task_offset = len(obs.task_correct)
        obs.tasks.append(d.tasks)
        arg_rows: list[int] = []
        for b, (i, pred) in enumerate(zip(idx, preds)):
            g = gold[i]
            gold_tasks: dict[tuple, set] = {}
            for t in g.tasks:
                gold_tasks.setdefault((t.span.start, t.span.end, t.type), set()).update(
                    (a.span.start, a.span.end, a.type) for a in t.arguments)
            for (s, e, ty, args), rows in zip(pred["tasks"], pred["argument_rows"]):
                key = (s, e, labels.task_types[ty])
                obs.task_correct.append(key in gold_tasks)
                for a, z, at, r in unique_arguments(args, rows):
                    arg_rows.append(r)
                    obs.argument_correct.append((a, z, labels.argument_types[at]) in gold_tasks.get(key, ()))
            layer = g.layer(labels.vocabulary)
            if layer is None:
                continue  # no gold grounding to judge the chunks by
            right = {(c.start, c.end, c.label) for c in chunks(layer.tags)}
            tags = repair_bio([labels.tags[k] for k in pred["tags"]])
            for c in chunks(tags):
                n = len(obs.chunk_correct)
                obs.chunk_correct.append((c.start, c.end, c.label) in right)
                obs.token_logits.append(d.grounding[b, c.start: c.end + 1].float())
                obs.token_tags += [tag_index[tags[k]] for k in range(c.start, c.end + 1)]
                obs.token_chunk += [n] * (c.end - c.start + 1)
        rows = torch.tensor(arg_rows, dtype=torch.long)
        a = d.arguments
        obs.arguments.append(SpanChoices(a.start[rows], a.end[rows], a.type[rows], a.chosen[rows], a.owner[rows]))
        obs.argument_owner += (a.owner[rows] + task_offset).tolist()
    return obs


def stack(parser, obs: Observations) -> "Stacked":
    labels = parser.labels
    return Stacked.of(obs, len(labels.task_types), len(labels.argument_types), len(labels.tags))


def calibrate(parser, gold, *, corpus: str, split: str | None) -> "Calibration":
    """Fit the temperatures of ``parser``'s model on ``gold`` (a dev split), with the ECE before and after."""
    s = stack(parser, observe(parser, gold))
    before = ece_table(s, Temperatures())
    temps = fit(s)
    return Calibration(temps, parser.weights_sha256, {"corpus": str(corpus), "split": split, "instructions": len(gold)},
                       {k: int(v) for k, v in zip(KINDS, (len(s.task_correct), len(s.argument_correct),
                                                          len(s.chunk_correct)))},
                       before, ece_table(s, temps))


def log_loss(scores: torch.Tensor, correct: torch.Tensor) -> float:
    p = scores.clamp(1e-7, 1 - 1e-7)
    return float(-(torch.where(correct, p.log(), (1 - p).log())).mean()) if len(p) else 0.0


def fit_temperature(loss, lo: float = 0.05, hi: float = 20.0) -> float:
    """The temperature in [lo, hi] minimising ``loss(T)``: a grid over log T, then golden-section search
    between the grid neighbours of the best point (the loss need not be convex in T)."""
    grid = [math.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * i / 60) for i in range(61)]
    values = [loss(t) for t in grid]
    best = min(range(len(grid)), key=values.__getitem__)
    a, b = math.log(grid[max(best - 1, 0)]), math.log(grid[min(best + 1, len(grid) - 1)])
    ratio = (math.sqrt(5) - 1) / 2
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = loss(math.exp(c)), loss(math.exp(d))
    for _ in range(40):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = loss(math.exp(c))
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = loss(math.exp(d))
    t = math.exp((a + b) / 2)
    return t if loss(t) <= values[best] else grid[best]


def fit(s: Stacked) -> Temperatures:
    """Temperatures for tasks, then arguments (their scores include the calibrated task's), then chunks. A kind
    with no observation, or only right (or only wrong) ones, keeps T = 1: there is nothing to fit."""
    def fitted(loss, correct: torch.Tensor) -> float:
        if len(correct) == 0 or bool(correct.all()) or not bool(correct.any()):
            return 1.0
        return round(fit_temperature(loss), 4)

    t_task = fitted(lambda t: log_loss(s.task_scores(t), s.task_correct), s.task_correct)
    t_arg = fitted(lambda t: log_loss(s.argument_scores(t, t_task), s.argument_correct), s.argument_correct)
    t_ground = fitted(lambda t: log_loss(s.chunk_scores(t), s.chunk_correct), s.chunk_correct)
    return Temperatures(t_task, t_arg, t_ground)


# -- calibration error ---------------------------------------------------------------------------------------
BINS = 15


@dataclass(frozen=True)
class Bin:
    low: float
    high: float
    count: int
    confidence: float  # mean score in the bin
    accuracy: float  # share right


def reliability(scores: torch.Tensor, correct: torch.Tensor, bins: int = BINS) -> list[Bin]:
    """Equal-width score bins (a score of 1 falls in the last)."""
    index = (scores * bins).long().clamp(max=bins - 1)
    out = []
    for b in range(bins):
        sel = index == b
        n = int(sel.sum())
        out.append(Bin(b / bins, (b + 1) / bins, n, float(scores[sel].mean()) if n else 0.0,
                       float(correct[sel].float().mean()) if n else 0.0))
    return out


def ece(scores: torch.Tensor, correct: torch.Tensor, bins: int = BINS) -> float:
    """Expected calibration error: Σ over bins of (share of elements) · |accuracy − mean score|."""
    n = len(scores)
    if n == 0:
        return 0.0
    return sum(b.count / n * abs(b.accuracy - b.confidence) for b in reliability(scores, correct, bins))


def ece_table(s: Stacked, temps: Temperatures) -> dict[str, float]:
    """ECE per kind and over all elements together (``all``)."""
    scores, correct = s.scores(temps), s.correct()
    out = {k: round(ece(scores[k], correct[k]), 4) for k in KINDS}
    out["all"] = round(ece(torch.cat([scores[k] for k in KINDS]), torch.cat([correct[k] for k in KINDS])), 4)
    return out


# -- the file ------------------------------------------------------------------------------------------------
@dataclass
class Calibration:
    temperatures: Temperatures
    weights_sha256: str
    fitted_on: dict  # corpus, split, instructions
    elements: dict[str, int]
    ece_before: dict[str, float]
    ece_after: dict[str, float]

    def to_json(self) -> str:
        d = asdict(self)
        return json.dumps({"format": FORMAT, **d}, indent=2) + "\n"


def save_calibration(folder: Path | str, cal: Calibration) -> Path:
    from tage_data.atomic import atomic_write

    path = Path(folder) / CALIBRATION_FILE
    with atomic_write(path) as f:
        f.write(cal.to_json())
    return path


def load_calibration(folder: Path | str) -> Calibration | None:
    path = Path(folder) / CALIBRATION_FILE
    if not path.exists():
        return None
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
        if d.get("format") != FORMAT:
            raise ValueError(f"format {d.get('format')!r}, expected {FORMAT!r}")
        return Calibration(Temperatures(**d["temperatures"]), d["weights_sha256"], d["fitted_on"], d["elements"],
                           d["ece_before"], d["ece_after"])
    except (ValueError, KeyError, TypeError) as e:
        raise InputError(f"unreadable calibration: {e}", file=str(path),
                         fix="fit it again: tage calibrate --model FOLDER --corpus DEV-CORPUS") from None
