"""A ``DatasetDict`` saved by ``tage export hf-datasets`` -> a canonical corpus (``tage import hf-datasets``),
lossless. The codec itself (instructions <-> Dataset rows) is :mod:`tage_data.exports.hf_datasets`; this is
its importer shape.
"""

from __future__ import annotations

from ..exports.hf_datasets import load_hf_datasets
from .base import ReadBack


class DatasetDictConverter(ReadBack):
    """A folder written by ``tage export hf-datasets`` (or any saved DatasetDict with its columns). Needs the
    ``hf`` extra."""

    default_name = "hf-datasets-import"
    read = staticmethod(load_hf_datasets)
