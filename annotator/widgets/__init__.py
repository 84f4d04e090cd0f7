"""Widgets of the annotator; each observes :class:`annotator.state.AnnotatorState`."""
