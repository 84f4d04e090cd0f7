"""Drive a real annotator process through Textual's pilot, key by key, for the SIGKILL test.

    python tests/annotator_kill_driver.py CORPUS KEYS.json [--reference OUT.jsonl]

After each key it waits until the app has handled it (every message queue in the app empty; Textual's
``pilot.press`` returning is not enough: under load it can return before a slow key, such as a big save,
was processed), then prints ``ACK n``.
With ``--reference`` it also writes the corpus state after every key (one JSON line per key), which is
what a killed run must recover to.
"""

from __future__ import annotations

import asyncio
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _annotator_helpers import press, settle  # noqa: E402

from annotator.app import AnnotatorApp  # noqa: E402
from annotator.state import AnnotatorState  # noqa: E402


def snapshot(state: AnnotatorState) -> list[str]:
    """The corpus as the annotator holds it, without timestamps (they differ run to run)."""
    return [ins.model_dump_json(exclude={"updated_at"}, exclude_defaults=True) for ins in state.store]


async def main(corpus: Path, keys: list[str], reference: Path | None) -> None:
    state = AnnotatorState.open(corpus, annotator="killer")
    app = AnnotatorApp(state)
    out = open(reference, "w") if reference else None
    async with app.run_test(size=(100, 30)) as pilot:
        await settle(app)
        print("ACK 0", flush=True)
        if out:
            out.write(json.dumps(snapshot(state)) + "\n")
        for n, key in enumerate(keys, 1):
            # returns once every message queue in the app is empty (not waiting for a save's thread, so that
            # kills land inside saves too)
            await press(pilot, key, saves=False)
            if out:
                out.write(json.dumps(snapshot(state)) + "\n")
            print(f"ACK {n}", flush=True)
    if out:
        out.close()


if __name__ == "__main__":
    ref = Path(sys.argv[4]) if len(sys.argv) > 4 and sys.argv[3] == "--reference" else None
    asyncio.run(main(Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text()), ref))
