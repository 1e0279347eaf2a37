"""The one atomic writer (taichi_cage/output/files.py): a target is either the old file or the
whole new one, never a half-written or planted file."""

from __future__ import annotations

import os

import pytest

from taichi_cage.output import files


def test_write_replaces_whole_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "summary.json"
    files.write_text(target, "old")
    files.write_text(target, "new")
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]
    assert oct(target.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def test_error_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    target = tmp_path / "table.csv"
    files.write_text(target, "complete")

    def broken(tmp):
        tmp.write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        files.write_with(target, broken)
    assert target.read_text() == "complete"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]


def test_a_planted_symlink_at_an_old_fixed_temporary_name_is_not_followed(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("keep")
    for name in (".summary.json.tmp", f".summary.json.tmp{os.getpid()}"):
        (tmp_path / name).symlink_to(victim)
    files.write_text(tmp_path / "summary.json", "result")
    assert victim.read_text() == "keep"
    assert (tmp_path / "summary.json").read_text() == "result"


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m
