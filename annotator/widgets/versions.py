"""Adjudication: every annotator's version of the open instruction, side by side (hidden for an instruction with
one version). What all versions have is in the task tree once; each row here is a difference, one column per
version, ``✔`` on the side the instruction holds now, ``▶`` on the row that ``o`` takes a version of."""

from __future__ import annotations

from rich.text import Text

from tage_data.agreement.merge import same_annotation

from ..versions import Difference, describe_side, holders
from .state_view import StateView

WINDOW = 6  # rows shown at once, around the current one


def _cell(text: str, width: int) -> str:
    return (text if len(text) <= width else text[:max(width - 1, 0)] + "…").ljust(width)


def _where(row: Difference) -> str:
    """The row's tier and parent, short (the record keeps the phrases): ``argument of Placing 0-0``."""
    if row.tier == "grounding":
        return f"chunk {row.parent[0]}"
    parent = " → ".join(f"{t} {s}-{e}" for s, e, t in row.parent)
    return f"{row.tier} of {parent}" if parent else row.tier


class VersionsPanel(StateView):
    def __init__(self, state, **kw):
        super().__init__(state, **kw)
        self._lines = -1

    def _changed(self, what: str) -> None:
        if what in ("message", "progress"):
            return
        st = self.state
        key = (st.current, None if st.current is None else st.store.version(st.current), st.difference, self.size.width)
        if key == self._shown:
            return
        self._shown = key
        shown = bool(st.versions)
        if self.display != shown:
            self.display = shown
        if shown:
            text = self.render_versions()
            lines = text.plain.count("\n")
            self.update(text, layout=lines != self._lines)
            self._lines = lines

    def on_resize(self) -> None:
        self._shown = None
        self.call_after_refresh(self._changed, "open")

    def render_versions(self, width: int | None = None) -> Text:
        st = self.state
        width = width or max(self.size.width, 60)
        alternatives, rows, ins = st.versions, st.differences, st.instruction
        out = Text()
        if not alternatives or ins is None:
            return out
        names = [a.name for a in alternatives]
        now = [a.name for a in alternatives if same_annotation(ins, a.instruction)]
        out.append("versions ", "bold")
        out.append("  ".join(f"{k} {n}" for k, n in enumerate(names, 1)), "bold magenta")
        out.append(f" · now {'the version of ' + ', '.join(now) if now else 'nobody’s version as a whole'}")
        out.append(" · j/k difference · o take one · w take a whole version\n", "dim")
        if not rows:
            out.append("the versions' texts differ: only a whole version can be taken (w)" if len(alternatives) > 1
                       else "no differences", "yellow")
            return out
        out.append(f"{len(rows)} difference{'s' if len(rows) != 1 else ''} (what all versions have is in the tree once)\n",
                   "dim")
        where_w = min(28, max(len(_where(r)) for r in rows))
        side_w = max(12, (width - where_w - 3 - 3 * len(names)) // len(names))
        out.append("   " + _cell("", where_w), "dim")
        for k, n in enumerate(names, 1):
            out.append(" │ " + _cell(f"{k} {n}", side_w), "bold magenta")
        out.append("\n")
        cur = min(st.difference, len(rows) - 1)
        first = max(0, min(cur - WINDOW // 2, len(rows) - WINDOW))
        if first:
            out.append(f"  … {first} more above\n", "dim")
        for r in range(first, min(len(rows), first + WINDOW)):
            row = rows[r]
            held = holders(row, ins)
            line = Text("▶" if r == cur else " ")
            # ✎: the instruction has none of the sides here (edited, or not decided yet)
            line.append("✎ " if not held else "  ", "yellow")
            line.append(_cell(_where(row), where_w), "bold" if r == cur else "")
            for n in names:
                mark = "✔ " if n in held else "  "
                line.append(" │ ")
                line.append(_cell(mark + describe_side(row, n), side_w), "green" if n in held else "")
            if r == cur:
                line.stylize("reverse", 0, 3 + where_w)
            out.append_text(line)
            out.append("\n")
        if first + WINDOW < len(rows):
            out.append(f"  … {len(rows) - first - WINDOW} more below\n", "dim")
        return out
