"""The scene's input error (its own module, so builders can raise it without importing the
loader)."""

import re

#: a message about one mooring line: its key, ``moorings.lines.K...``, up to the first ": "
_LINE_KEY = re.compile(r"^(moorings\.lines\.(\d+)[^:\s]*)(?=:)")


class SceneError(ValueError):
    """Bad scene input; ``str(err)`` is a one-line message naming the key."""


def name_the_line(message: str, lines) -> str:
    """``message`` with the name of the mooring line its key points at after that key
    (``moorings.lines.1.length_m (line 'm90'): ...``): a line is known by its name, not its
    index. ``lines``: the scene's ``moorings.lines``."""
    hit = _LINE_KEY.match(message)
    if not hit or int(hit.group(2)) >= len(lines):
        return message
    k = int(hit.group(2))
    name = lines[k].name or f"line{k}"
    return f"{hit.group(1)} (line {name!r}){message[hit.end():]}"
