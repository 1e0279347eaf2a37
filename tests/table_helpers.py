"""Sweep-table fixtures' shared writer: rows of dicts to a results.csv-like file."""

import csv
from pathlib import Path


def write_table(path: Path, rows: list[dict]) -> Path:
    """``rows`` as CSV at ``path``, the columns in the order they first appear."""
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    return path
