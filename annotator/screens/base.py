"""What every screen of the annotator shares: it says when it is ready for keys (see annotator.keyrouter)."""

from __future__ import annotations


class KeyReady:
    """Mixed into a Screen: ``ready`` turns true once the screen's own ``on_mount`` has run (Textual calls the
    handlers of every class of the MRO, this one after the screen's), so that keys typed ahead of the screen
    wait for it instead of going to the screen below or to nothing."""

    ready = False

    def on_mount(self) -> None:
        self.ready = True
        router = getattr(self.app, "key_router", None)
        if router is not None:
            router.poke()
