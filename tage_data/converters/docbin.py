"""spaCy DocBin files written by ``tage export spacy`` -> a canonical corpus (``tage import spacy``), lossless.

The codec itself (instructions <-> Docs) is :mod:`tage_data.exports.docbin`; this is its importer shape.
"""

from __future__ import annotations

from ..exports.docbin import read_docbin
from .base import ReadBack


class DocBinConverter(ReadBack):
    """An export folder of ``<split>.spacy`` files, or one such file. Needs the ``nlp`` extra."""

    default_name = "spacy-import"
    read = staticmethod(read_docbin)
