"""What every screen of the annotator shares: it says when it is ready for keys (see annotator.keyrouter), and
its state views draw, when it is uncovered, what changed while it was not (see widgets.state_view)."""

from __future__ import annotations

from ..widgets.state_view import catch_up_views


class AnnotatorScreen:
    """Mixed into every Screen of the annotator. ``ready`` turns true once the screen's own ``on_mount`` has
    run (Textual calls the handlers of every class of the MRO, this one after the screen's), so that keys typed
    ahead of the screen wait for it instead of going to the screen below or to nothing. On resume (the screen
    above it closed) its state views draw what they missed."""

    ready = False

    def on_mount(self) -> None:
        self.ready = True
        router = getattr(self.app, "key_router", None)
        if router is not None:
            router.poke()

    def on_screen_resume(self) -> None:
        catch_up_views(self)
