"""The scene's input error (its own module, so builders can raise it without importing the
loader)."""


class SceneError(ValueError):
    """Bad scene input; ``str(err)`` is a one-line message naming the key."""
