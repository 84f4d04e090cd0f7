"""Key bindings: the defaults the issue fixes (external scripts and tests rely on them) and a user file.

Every binding has an id (``queue.down``, ``instruction.task`` ...). A key file overrides any of them::

    # ~/.config/tage/annotator-keys.toml (or pass --keys FILE; JSON works too)
    "instruction.task" = "T"
    "instruction.argument" = "a,ctrl+a"

The app hands the merged mapping to Textual's keymap, so the screens' bindings and the help screen agree.
"""

from __future__ import annotations

import json
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

from tage_data.errors import InputError


@dataclass(frozen=True)
class KeyAction:
    id: str
    keys: str  # comma-separated Textual key names
    action: str  # the Textual action it runs
    description: str
    show: bool = True  # shown in the footer
    short: str = ""  # the footer's label (the description when empty)


# Order matters only for the help screen.
ACTIONS: tuple[KeyAction, ...] = (
    # the queue (list of instructions)
    KeyAction("queue.down", "j,down", "cursor_down", "next row", short="down"),
    KeyAction("queue.up", "k,up", "cursor_up", "previous row", short="up"),
    KeyAction("queue.next", "n", "cursor_down", "next instruction (as j)", show=False),
    KeyAction("queue.previous", "p", "cursor_up", "previous instruction (as k)", show=False),
    KeyAction("queue.page_down", "pagedown", "page(1)", "a screenful down", show=False),
    KeyAction("queue.page_up", "pageup", "page(-1)", "a screenful up", show=False),
    KeyAction("queue.top", "home", "jump(0)", "first row", show=False),
    KeyAction("queue.bottom", "end", "jump(-1)", "last row", show=False),
    KeyAction("queue.open", "enter", "open", "open the instruction", short="open"),
    KeyAction("queue.search", "slash", "search", "filter: text, status:, type:, problem:", short="filter"),
    KeyAction("queue.clear", "escape", "clear_filter", "clear the filter", show=False),
    # the instruction view
    KeyAction("instruction.left", "left", "move(-1)", "token cursor left", show=False),
    KeyAction("instruction.right", "right", "move(1)", "token cursor right", show=False),
    KeyAction("instruction.extend_left", "shift+left", "extend(-1)", "extend the selection left", show=False),
    KeyAction("instruction.extend_right", "shift+right", "extend(1)", "extend the selection right", show=False),
    KeyAction("instruction.first", "home", "move_to(0)", "token cursor to the first token", show=False),
    KeyAction("instruction.last", "end", "move_to(-1)", "token cursor to the last token", show=False),
    KeyAction("instruction.extend_first", "shift+home", "extend_to(0)", "extend the selection to the first token", show=False),
    KeyAction("instruction.extend_last", "shift+end", "extend_to(-1)", "extend the selection to the last token", show=False),
    KeyAction("instruction.find", "f", "find(False)", "jump to a token: type a few of its letters", show=False),
    KeyAction("instruction.find_extend", "F", "find(True)", "extend the selection to a token you type", show=False),
    KeyAction("instruction.element_down", "down", "element(1)", "next element of the task tree", show=False),
    KeyAction("instruction.element_up", "up", "element(-1)", "previous element of the task tree", show=False),
    KeyAction("instruction.task", "t", "task", "mark the selection as a task", short="task"),
    KeyAction("instruction.argument", "a", "argument", "add the selection as an argument of the current task", short="arg"),
    KeyAction("instruction.reuse", "r", "reuse", "reuse an existing span as an argument (sharing, second type, coreference)", short="reuse"),
    KeyAction("instruction.modifier", "m", "modifier", "add the selection as a modifier of the current argument", short="mod"),
    KeyAction("instruction.ground", "g", "ground", "ground the selection to a detector class", short="ground"),
    KeyAction("instruction.grounding_mode", "ctrl+g", "grounding_mode", "grounding mode on/off: x then removes the grounding chunk under the cursor", show=False),
    KeyAction("instruction.vocabulary", "v", "vocabulary", "switch grounding layer (vocabulary)", show=False),
    KeyAction("instruction.edit", "e", "edit", "change the type of the current element", short="retype"),
    KeyAction("instruction.boundaries", "b", "boundaries", "set the current element's span to the selection", short="span"),
    KeyAction("instruction.delete", "x", "delete", "delete the current element (grounding chunk under the cursor if none); on a suggestion: reject it", short="del"),
    KeyAction("instruction.accept", "y", "accept", "accept the suggestion chosen in the tree (up/down)", show=False),
    KeyAction("instruction.accept_all", "A", "accept_all", "accept every open suggestion of the instruction", show=False),
    KeyAction("instruction.task_up", "left_square_bracket", "move_task(-1)", "move the current task earlier", show=False),
    KeyAction("instruction.task_down", "right_square_bracket", "move_task(1)", "move the current task later", show=False),
    KeyAction("instruction.done", "d", "done", "mark the instruction done and go to the next", short="done"),
    KeyAction("instruction.review", "exclamation_mark", "review", "mark the instruction needs review, with a note saying why", short="review"),
    KeyAction("instruction.note", "c", "note", "edit the instruction's notes (comments)", show=False),
    KeyAction("instruction.next", "n", "next", "next instruction", short="next"),
    KeyAction("instruction.previous", "p", "previous", "previous instruction", short="prev"),
    KeyAction("instruction.back", "escape", "back", "back to the list", show=False),
    # adjudication: the instruction view of an instruction that a merge kept several versions of
    KeyAction("adjudicate.next", "j", "difference(1)", "next difference between the versions", show=False),
    KeyAction("adjudicate.previous", "k", "difference(-1)", "previous difference between the versions", show=False),
    KeyAction("adjudicate.take", "o", "take", "take one annotator's version of the current difference", show=False),
    KeyAction("adjudicate.take_whole", "w", "take_whole", "take one annotator's whole version of the instruction", show=False),
    # everywhere
    KeyAction("app.undo", "u", "undo", "undo", short="undo"),
    KeyAction("app.redo", "ctrl+r", "redo", "redo", show=False),
    KeyAction("app.save", "ctrl+s", "save", "save (in the background)", short="save"),
    KeyAction("app.help", "question_mark", "help", "help: every key", short="help"),
    KeyAction("app.guidelines", "G", "guidelines", "annotation guidelines", show=False),
    KeyAction("app.quit", "q", "quit_saving", "save and quit", short="quit"),
)

BY_ID = {a.id: a for a in ACTIONS}


def default_keys() -> dict[str, str]:
    return {a.id: a.keys for a in ACTIONS}


def default_key_file() -> Path:
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "tage" / "annotator-keys.toml"


def load_keymap(path: Path | None) -> dict[str, str]:
    """User overrides from a TOML or JSON file (``{binding id: "key[,key]"}``); {} when there is no file."""
    if path is None:
        path = default_key_file()
        if not path.exists():
            return {}
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read the key file: {e.strerror}", file=str(path)) from None
    try:
        data = json.loads(raw) if path.suffix == ".json" else tomllib.loads(raw.decode("utf-8"))
    except (json.JSONDecodeError, tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"not valid {'JSON' if path.suffix == '.json' else 'TOML'}: {e}", file=str(path),
                         fix='write lines like "instruction.task" = "T"') from None
    out: dict[str, str] = {}
    for key, value in data.items():
        if key not in BY_ID:
            raise InputError(f"unknown binding id {key!r}", file=str(path), line=_line_of(raw, key),
                             fix="binding ids are listed on the help screen (?) and in docs/annotator.md")
        if not isinstance(value, str) or not value.strip():
            raise InputError(f"binding {key!r} needs a string of keys such as \"t\" or \"t,ctrl+t\"", file=str(path),
                             line=_line_of(raw, key))
        out[key] = value
    clash = conflicts(effective_keys(out))
    if clash:
        key, first, second = clash[0]
        culprit = second if second in out else first
        raise InputError(f"key {display_key(key)!r} is bound to both {first} and {second}; one of them could never run",
                         file=str(path), line=_line_of(raw, culprit),
                         fix=f"give {culprit} another key (the keys in use are on the help screen, ?)")
    return out


def _line_of(raw: bytes, binding_id: str) -> int | None:
    for n, line in enumerate(raw.decode("utf-8", "replace").splitlines(), 1):
        if binding_id in line:
            return n
    return None


def conflicts(keys: dict[str, str]) -> list[tuple[str, str, str]]:
    """(key, binding id, binding id) for every key two bindings share where both are reachable: within a
    screen, or a screen's and the app's (the screen's would hide the app's)."""
    out = []
    for scopes in (("queue.",), ("instruction.", "adjudicate.")):  # the bindings of one screen
        seen: dict[str, str] = {}
        for a in ACTIONS:
            if not a.id.startswith((*scopes, "app.")):
                continue
            for k in (k.strip() for k in keys.get(a.id, a.keys).split(",")):
                other = seen.get(k)
                if other is not None and other != a.id and BY_ID[other].action != a.action:
                    out.append((k, other, a.id))
                seen.setdefault(k, a.id)
    return out


def effective_keys(overrides: dict[str, str]) -> dict[str, str]:
    return {**default_keys(), **overrides}


def bindings(prefix: str):
    """Textual bindings of one group (``queue``, ``instruction``, ``adjudicate``) or the app, with their ids."""
    from textual.binding import Binding

    return [Binding(a.keys, a.action, a.short or a.description, show=a.show, id=a.id, tooltip=a.description)
            for a in ACTIONS if a.id.startswith(prefix + ".")]


def display_key(keys: str) -> str:
    names = {"slash": "/", "question_mark": "?", "left_square_bracket": "[", "right_square_bracket": "]",
             "exclamation_mark": "!", "pagedown": "PgDn", "pageup": "PgUp"}
    return ", ".join(names.get(k.strip(), k.strip()) for k in keys.split(","))
