"""Fuzzy matching for the pickers: the query's letters in order, scored so that prefix and word-start hits
win ("pl" → Placing before Operational_state)."""

from __future__ import annotations


def score(query: str, name: str) -> float | None:
    """A score (higher is better) when every character of ``query`` occurs in ``name`` in order, else None."""
    q, n = query.lower(), name.lower()
    if not q:
        return 0.0
    if n.startswith(q):
        return 1000.0 - len(n)
    if q in n:
        return 500.0 - n.index(q)
    total, pos, prev = 0.0, 0, -2
    for ch in q:
        found = n.find(ch, pos)
        if found < 0:
            return None
        if found == prev + 1:
            total += 5  # consecutive letters
        if found == 0 or n[found - 1] in "_-@ ":
            total += 10  # start of a word
        total -= found - pos  # gaps cost
        prev, pos = found, found + 1
    return total


def rank(query: str, names: list[str]) -> list[str]:
    """``names`` that match ``query``, best first; ties keep the given order (so "usual first" survives)."""
    scored = [(s, i, name) for i, name in enumerate(names) if (s := score(query, name)) is not None]
    scored.sort(key=lambda x: (-x[0], x[1]) if query else x[1])
    return [name for _, _, name in scored]
