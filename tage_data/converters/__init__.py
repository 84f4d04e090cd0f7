"""Converters from public corpora into the canonical tagE format."""
