"""Stratified, leak-free, stable corpus splits (``tage split``). See docs/split.md.

* :mod:`.features` — compact per-instruction features (label ids, link digests, word-id sets);
* :mod:`.units` — leakage units (same text by ``identity_key`` or same provenance group, closed by union-find);
* :mod:`.stratify` — iterative stratification (Sechidis et al. 2011) with exact sizes and refinement;
* :mod:`.overlap` — lexical-overlap measures and the pass that meets a ceiling;
* :mod:`.core` — the whole splitter on features; :mod:`.pipeline` — on corpus files; :mod:`.report` — output.
"""

from .core import MIN_SUPPORT, SplitResult, split_features
from .features import DEFAULT_FAMILIES, GROUP_KEYS, LABEL_FAMILIES, FeatureBuilder, Features
from .overlap import CEILING_MEASURES, MEASURES
from .pipeline import REPORT_FILE, SplitOptions, split_corpus
from .targets import SplitSpec, parse_ceilings, parse_split_spec

__all__ = [
    "CEILING_MEASURES", "DEFAULT_FAMILIES", "FeatureBuilder", "Features", "GROUP_KEYS", "LABEL_FAMILIES",
    "MEASURES", "MIN_SUPPORT", "REPORT_FILE", "SplitOptions", "SplitResult", "SplitSpec", "parse_ceilings",
    "parse_split_spec", "split_corpus", "split_features",
]
