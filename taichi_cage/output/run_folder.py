"""Reading a finished run's files for ``render`` and ``plot`` (json only, no Taichi).

A file that is there but cannot be used — a ``summary.json`` that is not a JSON object of
fields (``[1, 2, 3]``), a field the titles format as a number that is not one, a snapshot
that is not a readable VTU — is a :class:`RunFileError`: one line naming the file, and the
command line's exit code 2, never a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path


class RunFileError(ValueError):
    """A run folder's file cannot be used; the message is one line naming it."""


#: summary fields that titles and figures format as numbers
NUMERIC_FIELDS = ("current_speed_m_s", "volume_initial_m3")
#: ``drawing`` fields (render titles) that are numbers
NUMERIC_DRAWING_FIELDS = ("egg_net_sinker_weight_N", "water_depth_m",
                          "lower_rim_tube_diameter_m")


def one_line(exc: BaseException, limit: int = 160) -> str:
    """An exception's message cut to its first line (meshio and XML parsers write several)."""
    text = str(exc).strip().splitlines()
    line = text[0] if text else type(exc).__name__
    return line if len(line) <= limit else line[: limit - 3] + "..."


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def read_summary(run_dir: str | Path, required: bool = True) -> dict:
    """``run_dir/summary.json`` as a dict, its display fields checked; a missing file is a
    :class:`RunFileError` when ``required``, else ``{}``."""
    path = Path(run_dir) / "summary.json"
    try:
        text = path.read_text()
    except FileNotFoundError:
        if not required:
            return {}
        raise RunFileError(f"{path}: no such file (not a run folder)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RunFileError(f"{path}: cannot read it ({one_line(exc)})") from None
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise RunFileError(f"{path}: not valid JSON ({one_line(exc)})") from None
    if not isinstance(data, dict):
        raise RunFileError(f"{path}: not a run summary (a JSON object of fields expected, "
                           f"got a {type(data).__name__})")
    for key in NUMERIC_FIELDS:
        if data.get(key) is not None and not _is_number(data[key]):
            raise RunFileError(f"{path}: {key}: a number expected (got {data[key]!r:.40})")
    draw = data.get("drawing")
    if draw is not None:
        if not isinstance(draw, dict):
            raise RunFileError(f"{path}: drawing: a JSON object expected (got a "
                               f"{type(draw).__name__})")
        for key in NUMERIC_DRAWING_FIELDS:
            if draw.get(key) is not None and not _is_number(draw[key]):
                raise RunFileError(f"{path}: drawing.{key}: a number expected (got "
                                   f"{draw[key]!r:.40})")
        waves = draw.get("waves")
        if waves is not None and not (isinstance(waves, dict) and all(
                isinstance(v, (list, int, float)) for v in waves.values())):
            raise RunFileError(f"{path}: drawing.waves: a JSON object of the waves' "
                               "components expected")
        sinkers = draw.get("bottom_sinkers")
        if sinkers and not (isinstance(sinkers, list) and len(sinkers) == 2
                            and all(_is_number(v) for v in sinkers)):
            raise RunFileError(f"{path}: drawing.bottom_sinkers: [count, weight_N] expected "
                               f"(got {sinkers!r:.40})")
    return data
