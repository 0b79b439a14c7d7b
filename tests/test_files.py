"""Atomic writes: the target holds the old or the new content, temporary files never stay behind."""

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from granpois.io.files import atomic_write_text, temporary_name, write_if_changed


def test_replaces_content_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "a.toml"
    path.write_text("old")
    atomic_write_text(path, "new")
    assert path.read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["a.toml"]


def test_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "a.csv"
    path.write_text("old")

    def refuse(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError):
        atomic_write_text(path, "new")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.csv"]


def test_temporary_names_differ_between_processes(tmp_path):
    name = temporary_name(tmp_path / "x")
    other = subprocess.run([sys.executable, "-c", "import sys; from granpois.io.files import temporary_name; "
                            "print(temporary_name(sys.argv[1]))", str(tmp_path / "x")],
                           capture_output=True, text=True, check=True).stdout.strip()
    assert name.parent == tmp_path and Path(other).parent == tmp_path and Path(other) != name


def test_mode_follows_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        atomic_write_text(tmp_path / "m", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "m").stat().st_mode) == 0o640


def test_write_if_changed(tmp_path):
    path = tmp_path / "s"
    assert write_if_changed(path, "a") is True
    mtime = path.stat().st_mtime_ns
    assert write_if_changed(path, "a") is False and path.stat().st_mtime_ns == mtime
    assert write_if_changed(path, "b") is True and path.read_text() == "b"
