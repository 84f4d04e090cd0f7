"""Several annotators on one queue (see docs/agreement.md).

* :mod:`.assign` — ``tage assign``: one queue per annotator, a seeded share given to several;
* :mod:`.agree` — ``tage agree``: F1 in tiers (task, task-argument, grounded tuple, modifiers; exact and relaxed),
  Krippendorff's alpha and Cohen's kappa over per-token labels, per-type tables, the disagreements;
* :mod:`.merge` — ``tage merge``: what the copies agree on, and every disagreement needs_review with all versions
  kept (and the reading side an adjudication screen needs);
* :mod:`.elements` — what is compared; :mod:`.measures` — the measures; :mod:`.corpora` — reading the copies;
  :mod:`.report` — tables and the PNG.
"""

from .agree import agreement_report
from .assign import assign_queue
from .merge import MERGE_KEY, alternatives_of, merge_corpora, merge_instruction, support, take_version

__all__ = ["MERGE_KEY", "agreement_report", "alternatives_of", "assign_queue", "merge_corpora", "merge_instruction",
           "support", "take_version"]
