"""Importers: one module per source, each a :class:`~tage_data.converters.base.Converter` (after the builders of
Hugging Face ``datasets``) that :func:`~tage_data.converters.base.import_corpus` writes as a canonical corpus.

``release`` (the tagE release CSVs), ``huric`` (HuRIC 2.1), ``alfred`` (ALFRED's crowd sentences), ``docbin``
and ``hf_datasets`` (the two lossless exports read back). The writers of the other direction are in
:mod:`tage_data.exports`.
"""
