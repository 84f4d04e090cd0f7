"""``tage annotate``: a keyboard-first Textual annotator for tagE corpora.

The model (:mod:`annotator.state`, :mod:`annotator.store`, :mod:`annotator.journal`, :mod:`annotator.edits`)
has no Textual in it; :mod:`annotator.app` with its screens and widgets observes it. See docs/annotator.md.
"""
