"""The validation panel: every finding of the foundation's validator for the open instruction, live."""

from __future__ import annotations

from rich.text import Text
from .state_view import StateView


def rows(text: str, width: int) -> int:
    """How many screen rows ``text`` takes wrapped at ``width`` (an upper bound: words may wrap earlier)."""
    width = max(width, 1)
    return sum(max(1, -(-len(line) // width) + 1) for line in text.split("\n"))


class ProblemsPanel(StateView):
    def _changed(self, what: str) -> None:
        if what in ("open", "edit"):
            text = self.render_problems()
            if text.plain == self._shown:
                return
            # the panel fills its box (min-height 100%): while the findings fit in it, its size does not
            # change and a repaint needs no layout pass; only findings that overflow the box need one
            box = self.parent.size.height if self.parent is not None else 0
            fits = max(rows(text.plain, self.size.width), rows(self._shown or "", self.size.width)) <= box
            self.update(text, layout=not fits)
            self._shown = text.plain

    def render_problems(self) -> Text:
        st = self.state
        if st.current is None:
            return Text("")
        findings = st.findings(st.current)
        if not findings:
            return Text("✔ no problems", "green")
        out = Text()
        for f in findings:
            colour = "red" if f.severity == "error" else "yellow"
            out.append(f"{'✘' if f.severity == 'error' else '⚠'} {f.code} ", colour)
            out.append(f.message)
            if f.fix:
                out.append(f"  (fix: {f.fix})", "dim")
            out.append("\n")
        return out
