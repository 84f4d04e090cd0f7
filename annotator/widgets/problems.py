"""The validation panel: every finding of the foundation's validator for the open instruction, live."""

from __future__ import annotations

from rich.text import Text
from .state_view import StateView


class ProblemsPanel(StateView):
    def _changed(self, what: str) -> None:
        if what in ("open", "edit"):
            text = self.render_problems()
            if text.plain == self._shown:
                return
            # repaint (with layout: long findings wrap) only when the findings changed
            self.update(text)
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
