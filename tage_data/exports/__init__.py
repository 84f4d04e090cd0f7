"""Writers of a canonical corpus in other formats, one small module per format, each with a reader.

``docbin`` (spaCy) and ``hf_datasets`` carry everything and read back to the same instructions;
``seq2seq`` and ``conll`` are views for training that drop information, listed in each module's ``DROPS``.
"""
