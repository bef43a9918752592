"""Folders built beside their place and swapped in only on success (``bolt.io.atomic``)."""

from __future__ import annotations

import pytest

from bolt.io.atomic import atomic_folder, is_replaceable_folder


def _tree(folder):
    return {str(p.relative_to(folder)): p.read_text() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_a_finished_folder_replaces_the_old_one_whole(tmp_path):
    out = tmp_path / "char"
    out.mkdir()
    (out / "report.json").write_text("old")
    (out / "stale.png").write_text("old picture")
    with atomic_folder(out) as work:
        assert work.parent == out.parent and work != out
        assert _tree(out) == {"report.json": "old", "stale.png": "old picture"}  # untouched while building
        (work / "report.json").write_text("new")
        (work / "sub").mkdir()
        (work / "sub" / "a.txt").write_text("a")
    assert _tree(out) == {"report.json": "new", "sub/a.txt": "a"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["char"]  # no temporary or old folder left


def test_a_failure_leaves_the_old_folder_as_it_was_and_keeps_the_attempt_apart(tmp_path):
    out, failed = tmp_path / "char", tmp_path / "char.failed"
    out.mkdir()
    (out / "report.json").write_text("good")
    failed.mkdir()
    (failed / "older.txt").write_text("an older failure")
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_folder(out, failed=failed) as work:
            (work / "report.json").write_text("failed")
            raise RuntimeError("boom")
    assert _tree(out) == {"report.json": "good"}
    assert _tree(failed) == {"report.json": "failed"}  # the older failure was replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["char", "char.failed"]


def test_a_failure_without_a_failed_folder_leaves_nothing(tmp_path):
    with pytest.raises(KeyError):
        with atomic_folder(tmp_path / "new") as work:
            (work / "x").write_text("x")
            raise KeyError("x")
    assert list(tmp_path.iterdir()) == []


def test_only_empty_folders_and_earlier_results_may_be_replaced(tmp_path):
    assert is_replaceable_folder(tmp_path / "absent")
    (tmp_path / "empty").mkdir()
    assert is_replaceable_folder(tmp_path / "empty")
    (tmp_path / "result").mkdir()
    (tmp_path / "result" / "report.json").write_text("{}")
    assert is_replaceable_folder(tmp_path / "result")
    (tmp_path / "home").mkdir()
    (tmp_path / "home" / "thesis.tex").write_text("years of work")
    assert not is_replaceable_folder(tmp_path / "home")
    (tmp_path / "file").write_text("x")
    assert not is_replaceable_folder(tmp_path / "file")


def test_without_an_atomic_exchange_the_old_folder_goes_only_after_the_new_is_in(tmp_path, monkeypatch):
    from bolt.io import atomic

    monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    out = tmp_path / "char"
    out.mkdir()
    (out / "report.json").write_text("old")
    with atomic_folder(out) as work:
        (work / "report.json").write_text("new")
    assert _tree(out) == {"report.json": "new"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["char"]
