"""Links planted inside a command's output folder, with real `mmp`
processes and real files (docs/design.md section 12.2): a link at a folder
the command writes into (a dataset's group folder, OUT/samples) is refused in
one line before anything changes; a link at a file the command writes whole
(a report, a plot) is replaced by the file. Nothing is ever written through
a link, so nothing lands outside the folder."""

import json
import os

import pytest

from run_helpers import SlowModel, mmp, model_flags, one_line_error


def tree(root):
    """{relative path: bytes} of every file under ``root`` (links as their target text)."""
    out = {}
    for base, dirs, files in os.walk(root):
        for name in dirs + files:
            path = os.path.join(base, name)
            rel = os.path.relpath(path, root)
            if os.path.islink(path):
                out[rel] = ("link", os.readlink(path))
            elif os.path.isfile(path):
                with open(path, "rb") as fh:
                    out[rel] = fh.read()
    return out


def gen(out, *extra):
    return mmp("gen", "--kind", "complexity", "--per-level", 1, "--seed", 4, "--out", out, *extra)


@pytest.mark.parametrize("target_kind", ["folder", "file", "dangling"])
def test_gen_force_refuses_a_group_folder_planted_as_a_link(tmp_path, target_kind):
    out, outside = tmp_path / "data", tmp_path / "outside"
    assert gen(out).returncode == 0
    outside.mkdir()
    (outside / "mine.txt").write_text("keep\n")
    target = {"folder": outside, "file": outside / "mine.txt", "dangling": outside / "nothing"}[target_kind]
    for f in (out / "level_3").iterdir():
        f.unlink()
    (out / "level_3").rmdir()
    (out / "level_3").symlink_to(target)
    before, before_outside = tree(out), tree(outside)
    text = one_line_error(gen(out, "--force"))
    assert "level_3: is a symbolic link" in text and "never written through a link" in text
    assert tree(outside) == before_outside  # no query file landed outside
    assert tree(out) == before  # refused before anything moved: the manifest and the other groups stay


def test_gen_force_still_replaces_a_planted_query_file_link_and_the_manifest_link(tmp_path):
    out, outside = tmp_path / "data", tmp_path / "precious.json"
    assert gen(out).returncode == 0
    outside.write_text("mine\n")
    for name in ("manifest.json", "level_2/query_1.json"):
        (out / name).unlink()
        (out / name).symlink_to(outside)
    proc = gen(out, "--force")
    assert proc.returncode == 0, proc.stderr
    assert outside.read_text() == "mine\n"
    for name in ("manifest.json", "level_2/query_1.json"):
        assert not (out / name).is_symlink() and json.loads((out / name).read_text())


def test_gen_never_reads_a_planted_manifest_link(tmp_path):
    """A manifest link pointing at another dataset's manifest must not name
    the folders gen cleans: only gen's own, regular manifest does."""
    out, other = tmp_path / "data", tmp_path / "other"
    assert gen(out).returncode == 0
    other.mkdir()
    (other / "manifest.json").write_text(json.dumps({"generator": "mmp_astar.datasets", "files": {"keep_1": 1}}))
    (out / "keep_1").mkdir()
    (out / "keep_1" / "query_1.json").write_text("{}\n")  # not gen's: no regular manifest names it
    (out / "manifest.json").unlink()
    (out / "manifest.json").symlink_to(other / "manifest.json")
    assert gen(out, "--force").returncode == 0
    assert (out / "keep_1" / "query_1.json").read_text() == "{}\n"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("links") / "complexity"
    assert gen(root).returncode == 0
    return root


def test_bench_refuses_a_samples_folder_planted_as_a_link_before_changing_anything(tmp_path, dataset):
    out, outside = tmp_path / "out", tmp_path / "outside"
    outside.mkdir()
    with SlowModel() as model:
        flags = ["bench", "--dataset", dataset, *model_flags(model.server, vlm=True), "--log-samples", "full"]
        first = mmp(*flags, "--out", out, "--limit", 2)
        assert first.returncode == 0, first.stderr
        for f in (out / "samples").iterdir():
            f.unlink()
        (out / "samples").rmdir()
        (out / "samples").symlink_to(outside)
        before = tree(out)
        sent = len(model.server.chat_requests)
        for extra in (("--force",), ("--resume",)):
            text = one_line_error(mmp(*flags, "--out", out, "--limit", 3, *extra))
            assert "samples: is a symbolic link" in text
        assert len(model.server.chat_requests) == sent  # refused before any call
    assert list(outside.iterdir()) == []  # no image written through the link
    assert tree(out) == before  # --force removed none of the run's files


@pytest.mark.parametrize("name", ["report.md", "summary.json", "operation_ratio_by_group.png", "report.html"])
def test_report_replaces_a_link_to_a_folder_at_a_report_file(tmp_path, dataset, name):
    out, outside = tmp_path / "out", tmp_path / "outside"
    assert mmp("bench", "--dataset", dataset, "--out", out, "--limit", 2).returncode == 0
    outside.mkdir()
    (outside / "mine.txt").write_text("keep\n")
    (out / name).unlink()
    (out / name).symlink_to(outside)
    proc = mmp("report", out)
    assert proc.returncode == 0, proc.stderr
    assert (out / name).is_file() and not (out / name).is_symlink()
    assert tree(outside) == {"mine.txt": b"keep\n"}
