"""Nothing lost, nothing crashes: unreadable status files, damaged outputs (checksums), and job
folders that a failing or killed re-run never empties or half-writes."""

import hashlib
import json
import os

import pytest
from click.testing import CliRunner
from tests.batch.batch_faults import attempts, fault_jobs, fault_manifest, kill_driver_mid_batch, wait_dead

from bolt.batch import DONE, QUARANTINED, JobStore, LocalExecutor, run_batch, summary_table, write_report
from bolt.batch.cli import command
from bolt.batch.worker import commit_dir

NAMES = ["ok-a", "ok-b", "ok-c"]


def run_local(jobs, root, *, timeout=None):
    with JobStore(root) as store, LocalExecutor(2) as pool:
        ran = run_batch(jobs, store, pool, timeout=timeout, poll_seconds=0.05)
        return [j.job_id for j in ran], store.census(jobs), {j.job_id: store.status(j.job_id) for j in jobs}


def cli(manifest, *args):
    return CliRunner().invoke(command, [str(manifest), "--no-progress", *args])


def attempt_counts(tmp_path, names=NAMES):
    return {n: len(attempts(tmp_path / "marks", n)) for n in names}


# -- status files --------------------------------------------------------------------------------
CORRUPTIONS = {
    "truncated": lambda text: text[: len(text) // 2].encode(),
    "garbage text": lambda text: b"}{ not json at all",
    "garbage bytes": lambda text: bytes(range(256)) * 3,
    "empty": lambda text: b"",
    "json but not a status": lambda text: b'[1, 2, 3]\n',
    "another job's status": lambda text: text.replace('"ok-b"', '"ok-c"').encode(),
}


@pytest.mark.parametrize("corruption", list(CORRUPTIONS))
def test_an_unreadable_status_file_is_named_in_a_warning_and_its_job_runs_again(tmp_path, corruption):
    manifest = fault_manifest(tmp_path, NAMES)
    assert cli(manifest).exit_code == 0
    status = tmp_path / "out" / "status" / "ok-b.json"
    status.write_bytes(CORRUPTIONS[corruption](status.read_text()))

    result = cli(manifest)  # resume: no traceback, the job whose state is unknown runs again
    assert result.exit_code == 0, result.output
    assert result.exception is None
    assert f"warning: status file {status} is unreadable" in result.output
    assert "2 already finished" in result.output and "1 jobs finished in this run" in result.output
    assert attempt_counts(tmp_path) == {"ok-a": 1, "ok-b": 2, "ok-c": 1}
    st = json.loads(status.read_text())  # rewritten, whole
    assert st["state"] == DONE and st["job_id"] == "ok-b" and st["checksums"]
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert any(str(status) in w for w in report["warnings"]) and report["census"]["ok"]
    assert (tmp_path / "out" / "jobs" / "ok-b" / "out.txt").read_text() == "ok-b\n"

    result = cli(manifest)  # and from then on all is well: no warning, nothing runs
    assert result.exit_code == 0 and "warning" not in result.output and "3 already finished" in result.output


def test_status_files_are_never_left_half_written(tmp_path):
    jobs = fault_jobs(NAMES, tmp_path / "marks")
    run_local(jobs, tmp_path / "out")
    status = tmp_path / "out" / "status"
    assert sorted(p.name for p in status.iterdir()) == [f"{n}.json" for n in NAMES]  # no temporaries
    for n in NAMES:
        assert json.loads((status / f"{n}.json").read_text())["state"] == DONE


# -- checksums -----------------------------------------------------------------------------------
def test_a_finished_job_records_the_checksum_of_every_output_file(tmp_path):
    jobs = fault_jobs(["ok-a"], tmp_path / "marks")
    _, census, statuses = run_local(jobs, tmp_path / "out")
    assert census["ok"]
    assert statuses["ok-a"].checksums == {"out.txt": hashlib.sha256(b"ok-a\n").hexdigest()}


DAMAGE = {
    "deleted": (lambda folder: (folder / "out.txt").unlink(), "out.txt missing"),
    "modified": (lambda folder: (folder / "out.txt").write_text("ok-X\n"), "out.txt modified"),  # same size
    "added": (lambda folder: (folder / "extra.txt").write_text("?"), "extra.txt not written by the job"),
    "folder deleted": (lambda folder: __import__("shutil").rmtree(folder), "the output folder is missing"),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_output_fails_the_census_and_a_resume_runs_that_job_again(tmp_path, damage):
    manifest = fault_manifest(tmp_path, NAMES)
    assert cli(manifest).exit_code == 0
    folder = tmp_path / "out" / "jobs" / "ok-b"
    stat = (folder / "out.txt").stat()
    harm, problem = DAMAGE[damage]
    harm(folder)
    if damage == "modified":  # the same size and times: only the checksum can tell
        os.utime(folder / "out.txt", ns=(stat.st_atime_ns, stat.st_mtime_ns))

    jobs = fault_jobs(NAMES, tmp_path / "marks")
    with JobStore(tmp_path / "out") as store:
        census = store.census(jobs)
        summary = write_report(jobs, store)
    assert not census["ok"] and census["done"] == 2 and census["damaged"] == {"ok-b": [problem]}
    table = summary_table(summary)
    assert "outputs + quarantined = inputs: NO" in table and f"damaged ok-b: {problem}" in table

    result = cli(manifest)
    assert result.exit_code == 0, result.output
    assert f"warning: output folder {folder} of done job ok-b is damaged ({problem})" in result.output
    assert "2 already finished" in result.output and "outputs + quarantined = inputs: yes" in result.output
    assert attempt_counts(tmp_path) == {"ok-a": 1, "ok-b": 2, "ok-c": 1}
    assert sorted(os.listdir(folder)) == ["out.txt"] and (folder / "out.txt").read_text() == "ok-b\n"


# -- job folders: built beside, swapped in on success only -----------------------------------------
@pytest.mark.parametrize("fail", ["raise", "crash", "hang"])
def test_a_rerun_that_fails_leaves_the_earlier_output_untouched(tmp_path, fail):
    marks = tmp_path / "marks"
    root = tmp_path / "out"
    run_local(fault_jobs(["ok-a", "ok-b"], marks), root)
    before = (root / "jobs" / "ok-a" / "out.txt").read_bytes()

    changed = fault_jobs(["ok-a"], marks, fail=fail) + fault_jobs(["ok-b"], marks)  # ok-a's entry changed
    ran, census, statuses = run_local(changed, root, timeout=2.0 if fail == "hang" else None)
    assert ran == ["ok-a"] and statuses["ok-a"].state == QUARANTINED
    assert len(attempts(marks, "ok-a")) == 1 + {"raise": 3, "crash": 2, "hang": 2}[fail]  # retries, max_crashes
    folder = root / "jobs" / "ok-a"
    assert sorted(os.listdir(folder)) == ["out.txt"] and (folder / "out.txt").read_bytes() == before
    assert sorted(os.listdir(root / "jobs")) == ["ok-a", "ok-b"]  # no attempt folder left behind
    assert census["ok"] and census["kept"] == ["ok-a"] and census["done"] == 1 and census["quarantined"] == 1
    assert wait_dead(attempts(marks, "ok-a")[1:]) == []


def test_a_driver_killed_during_a_rerun_leaves_the_earlier_output_in_place(tmp_path):
    marks = tmp_path / "marks"
    (marks).mkdir()
    (marks / "gate").write_text("")
    manifest = fault_manifest(tmp_path, ["gate-a"])
    assert cli(manifest).exit_code == 0
    folder = tmp_path / "out" / "jobs" / "gate-a"
    before = {p.name: p.read_bytes() for p in folder.iterdir()}

    (marks / "gate").unlink()  # the re-run is held mid-job (its partial file written) ...
    manifest = fault_manifest(tmp_path, ["gate-a"], changed="yes")
    kill_driver_mid_batch(manifest, after_done=0, until=lambda: len(attempts(marks, "gate-a")) == 2)
    assert len(attempts(marks, "gate-a")) == 2
    assert wait_dead(attempts(marks, "gate-a")) == []  # ... and the driver killed, its worker with it
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before  # no partial folder in its place

    (marks / "gate").write_text("")
    result = cli(manifest)
    assert result.exit_code == 0, result.output
    assert sorted(os.listdir(tmp_path / "out" / "jobs")) == ["gate-a"]
    assert sorted(os.listdir(folder)) == ["out.txt"]


def test_a_folder_parked_by_a_commit_killed_half_way_is_put_back(tmp_path):
    # where a filesystem cannot swap two folders in one step, the commit parks the old folder in
    # the attempt's folder, then renames the new one in: killed in between, the old one comes back
    jobs = fault_jobs(["ok-a"], tmp_path / "marks")
    run_local(jobs, tmp_path / "out")
    jobs_dir = tmp_path / "out" / "jobs"
    (jobs_dir / ".tmp-2-ok-a" / "ok-a").mkdir(parents=True)  # the new attempt's output, half-written
    (jobs_dir / ".tmp-2-ok-a" / "ok-a" / "partial.txt").write_text("x")
    os.rename(jobs_dir / "ok-a", jobs_dir / ".tmp-2-ok-a" / "previous")
    with JobStore(tmp_path / "out") as store:
        assert sorted(os.listdir(jobs_dir)) == ["ok-a"]
        assert (jobs_dir / "ok-a" / "out.txt").read_text() == "ok-a\n"
        assert store.census(jobs)["ok"] and any("put back" in w for w in store.warnings)


@pytest.mark.parametrize("swap", [True, False], ids=["exchange", "two-renames"])
def test_commit_dir_replaces_a_folder_whole(tmp_path, monkeypatch, swap):
    import bolt.io.atomic as atomic

    if not swap:
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    final, new, aside = tmp_path / "job", tmp_path / "scratch" / "job", tmp_path / "scratch" / "previous"
    final.mkdir()
    (final / "old.txt").write_text("old")
    new.mkdir(parents=True)
    (new / "new.txt").write_text("new")
    commit_dir(new, final, aside=aside)
    assert os.listdir(final) == ["new.txt"] and not new.exists() and not aside.exists()
    fresh = tmp_path / "scratch" / "fresh"
    fresh.mkdir()
    commit_dir(fresh, tmp_path / "other", aside=aside)  # nothing to replace
    assert (tmp_path / "other").is_dir() and not fresh.exists()


def test_a_commit_that_fails_puts_the_earlier_folder_back(tmp_path, monkeypatch):
    import bolt.io.atomic as atomic

    monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    final = tmp_path / "job"
    final.mkdir()
    (final / "old.txt").write_text("old")
    with pytest.raises(FileNotFoundError):
        commit_dir(tmp_path / "missing", final, aside=tmp_path / "previous")
    assert os.listdir(final) == ["old.txt"]
