"""Screens of the annotator: the queue, the instruction view, pickers, confirmation and help."""
