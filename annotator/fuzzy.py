"""Fuzzy matching for the pickers.

A name matches when the query's letters occur in it in order. Matches are ranked in tiers — the exact name
(ignoring case), then names that start with the query, then names with a word that starts with it
("state" → Operational_state), then names that contain it, then the scattered matches — and within a
tier the names the context prefers come first (the types the current task usually takes, the type an
element has now or the reused span already has), then the shorter name, then the list's order.
"""

from __future__ import annotations

_WORD_BREAKS = "_-@ ./"


def tier(query: str, name: str) -> tuple[int, float] | None:
    """(tier, score within the tier; lower is better) when ``query`` matches ``name``, else None."""
    q, n = query.lower(), name.lower()
    if not q:
        return (0, 0.0)
    if n == q:
        return (0, 0.0)
    if n.startswith(q):
        return (1, 0.0)
    at = n.find(q)
    if at >= 0:
        word_start = any(n[i - 1] in _WORD_BREAKS or (name[i].isupper() and name[i - 1].islower())
                         for i in range(1, len(n)) if n.startswith(q, i))
        return (2, 0.0) if word_start else (3, float(at))
    gaps, pos, prev, starts = 0.0, 0, -2, 0
    for ch in q:
        found = n.find(ch, pos)
        if found < 0:
            return None
        if found == 0 or n[found - 1] in _WORD_BREAKS:
            starts += 1
        elif found != prev + 1:
            gaps += found - pos
        prev, pos = found, found + 1
    return (4, gaps - 10 * starts)


def rank(query: str, names: list[str], prefer: frozenset[str] | set[str] = frozenset()) -> list[str]:
    """``names`` that match ``query``, best first (see the module doc); an empty query keeps the order."""
    if not query:
        return list(names)
    scored = []
    for i, name in enumerate(names):
        t = tier(query, name)
        if t is not None:
            scored.append((t[0], name not in prefer, t[1], len(name), i, name))
    scored.sort()
    return [s[-1] for s in scored]
