"""Atomic writes: whole or nothing, with the permissions of a plain open()."""

import os

import pytest

from velosim.store.atomic import atomic_path, atomic_write_text


def test_write_replaces_whole_file(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old")
    atomic_write_text(target, "new content")
    assert target.read_text() == "new content"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_failure_leaves_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("writer failed")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_permissions_follow_umask(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "r.html", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "r.html").stat().st_mode & 0o777 == 0o644


def test_suffix_is_kept_for_format_sniffing(tmp_path):
    with atomic_path(tmp_path / "plot.png") as tmp:
        assert tmp.suffix == ".png"
        tmp.write_bytes(b"\x89PNG")


def test_a_missing_directory_is_an_error_and_is_not_created(tmp_path):
    """Issue 9: ``atomic_path`` made missing parents (as root, /nonexistent/x.csv created
    /nonexistent). Every writer goes through it; now a missing directory is an error."""
    target = tmp_path / "missing" / "deeper" / "out.csv"
    with pytest.raises(FileNotFoundError, match="no such directory") as info:
        atomic_write_text(target, "x")
    assert info.value.filename == str(target.parent)
    assert list(tmp_path.iterdir()) == []


def test_a_file_in_the_way_is_an_error(tmp_path):
    (tmp_path / "file").write_text("in the way")
    with pytest.raises(FileNotFoundError, match="not a directory"):
        atomic_write_text(tmp_path / "file" / "out.csv", "x")
    assert [p.name for p in tmp_path.iterdir()] == ["file"]
