"""Output files (files.py): private temporary file, atomic replace, no planted
link followed, nothing left behind on failure."""

import os
import stat
from pathlib import Path

import pytest

from mmp_astar import files as F
from mmp_astar.errors import InputError, MMPError

from repo_paths import DEMO


def _cli(*args, cwd=None):
    from run_helpers import mmp

    return mmp(*args, cwd=cwd, timeout=120)


def test_render_does_not_follow_a_link_planted_at_the_old_tmp_name(tmp_path):
    """`mmp render` wrote through out/p.png.tmp: a symlink planted there made it
    overwrite the link's target."""
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (out / "p.png.tmp").symlink_to(victim)
    done = _cli("render", "--map", str(DEMO), "--out", str(out / "p.png"), "--size", "128")
    assert done.returncode == 0, done.stderr
    assert victim.read_text() == "precious\n"
    assert (out / "p.png.tmp").is_symlink() and os.readlink(out / "p.png.tmp") == str(victim)
    assert (out / "p.png").read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    assert sorted(p.name for p in out.iterdir()) == ["p.png", "p.png.tmp"]  # no temp file left


def test_a_link_at_the_target_is_replaced_not_followed(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (tmp_path / "report.md").symlink_to(victim)
    F.atomic_write_text(tmp_path / "report.md", "new\n")
    assert victim.read_text() == "precious\n"
    assert not (tmp_path / "report.md").is_symlink() and (tmp_path / "report.md").read_text() == "new\n"


def test_failed_replace_leaves_the_old_file_and_no_temp_file(tmp_path, monkeypatch):
    target = tmp_path / "results.csv"
    target.write_text("old\n")

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(F.os, "replace", broken_replace)
    with pytest.raises(MMPError, match="results.csv.*No space left") as failed:
        F.atomic_write_text(target, "new\n")
    assert not isinstance(failed.value, InputError)  # the disk's failure, not the user's (exit 1)
    monkeypatch.undo()
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv"]


def test_failed_write_leaves_no_temp_file(tmp_path, monkeypatch):
    def broken_fsync(fd):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(F.os, "fsync", broken_fsync)
    with pytest.raises(MMPError, match="Input/output error"):
        F.atomic_write_bytes(tmp_path / "p.png", b"data")
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


def test_mode_follows_the_umask_and_temp_names_are_private(tmp_path):
    F.atomic_write_text(tmp_path / "a.json", "{}")
    assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o666 & ~F._UMASK
    # Two writers never share a temporary name (mkstemp, O_EXCL).
    seen = set()
    real = F.tempfile.mkstemp

    def spy(*args, **kwargs):
        fd, name = real(*args, **kwargs)
        seen.add(name)
        return fd, name

    F.tempfile.mkstemp = spy
    try:
        for _ in range(5):
            F.atomic_write_text(tmp_path / "a.json", "{}")
    finally:
        F.tempfile.mkstemp = real
    assert len(seen) == 5 and all(Path(n).parent == tmp_path for n in seen)


@pytest.mark.parametrize(
    "where, needle",
    [
        ("folder", "is a folder"),
        ("under_file", "is not a folder"),
        ("missing", "does not exist"),
    ],
)
def test_bad_out_paths_are_one_line_exit_2(tmp_path, where, needle):
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "a_dir.png").mkdir()
    out = {
        "folder": tmp_path / "a_dir.png",
        "under_file": tmp_path / "a_file" / "p.png",
        "missing": tmp_path / "nope" / "p.png",
    }[where]
    done = _cli("render", "--map", str(DEMO), "--out", str(out), "--size", "128")
    assert done.returncode == 2 and needle in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_unwritable_out_folder_is_one_line_exit_2(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        done = _cli("render", "--map", str(DEMO), "--out", str(ro / "p.png"), "--size", "128")
    finally:
        ro.chmod(0o700)
    assert done.returncode == 2 and "cannot write" in done.stderr, done.stderr
