"""``tage annotate``: a keyboard-first Textual annotator for tagE corpora.

The model (:mod:`annotator.state`, :mod:`annotator.store`, :mod:`annotator.journal`, :mod:`annotator.saving`,
:mod:`annotator.edits`, :mod:`annotator.filters`) has no Textual in it; :mod:`annotator.app` with its screens
and widgets observes it, and :mod:`annotator.keyrouter` hands it the terminal's keys in order. See
docs/annotator.md.
"""
