"""Output files trust nothing on disk (issue 23, items 2, 4, 5): no write follows a link, every write is atomic
and ``fsync``-ed, a run holds its folder, and a run's manifest lists (and a report removes) what an earlier run
left."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from rpcsym.cli.main import main
from rpcsym.core import outputs
from rpcsym.core.outputs import (MANIFEST_NAME, folder_lock, open_atomic, output_run, record, write_atomic,
                                 write_text_atomic)


def cli(capsys, *argv):
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture()
def victim(tmp_path):
    v = tmp_path / "victim"
    v.write_text("keep me")
    return v


def test_atomic_writers_replace_a_planted_link(tmp_path, victim):
    for i, write in enumerate((lambda p: write_text_atomic(p, "new"),
                               lambda p: write_atomic(p, lambda fh: fh.write(b"new")))):
        target = tmp_path / f"f{i}.csv"
        target.symlink_to(victim)
        write(target)
        assert victim.read_text() == "keep me" and not target.is_symlink() and target.read_text() == "new"
    target = tmp_path / "g.csv"
    target.symlink_to(victim)
    with open_atomic(target) as fh:
        fh.write("a,b\r\n")
    assert victim.read_text() == "keep me" and target.read_bytes() == b"a,b\r\n"


def test_atomic_write_interrupted_leaves_the_old_file(tmp_path, monkeypatch):
    """A write that fails half-way (a full disk, a signal) leaves the old file whole and no temporary."""
    target = tmp_path / "x.csv"
    target.write_text("old complete file\n")

    def half(fh):
        fh.write("new, half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError):
        with open_atomic(target) as fh:
            half(fh)
    assert target.read_text() == "old complete file\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.csv"]
    synced = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(fd), real(fd))[1])
    write_text_atomic(target, "new\n")
    assert synced and target.read_text() == "new\n"


def test_killed_writer_leaves_no_truncated_file(tmp_path):
    """SIGKILL in the middle of a write: the target is the old file (the new one never appears truncated)."""
    target = tmp_path / "big.csv"
    target.write_text("old\n")
    code = ("import os, signal, sys\n"
            "from rpcsym.core.outputs import open_atomic\n"
            "with open_atomic(sys.argv[1]) as fh:\n"
            "    fh.write('row\\n' * 100000)\n"
            "    fh.flush()\n"
            "    os.kill(os.getpid(), signal.SIGKILL)\n")
    proc = subprocess.run([sys.executable, "-c", code, str(target)], capture_output=True)
    assert proc.returncode == -9
    assert target.read_text() == "old\n"


def test_run_manifest_and_stale_files(tmp_path):
    out = tmp_path / "r"
    out.mkdir()
    with output_run(out, program="test") as run:
        write_text_atomic(out / "a.md", "a")
        write_text_atomic(out / "b.md", "b")
        write_text_atomic(out / "c.md", "c")
        (out / "user.txt").write_text("not ours")
        record(out / "worker.png")  # written by another process
        (out / "worker.png").write_bytes(b"png")
    doc = json.loads((out / MANIFEST_NAME).read_text())
    assert [e["name"] for e in doc["files"]] == ["a.md", "b.md", "c.md", "worker.png"]
    assert doc["files"][0]["bytes"] == 1 and len(doc["files"][0]["sha256"]) == 64
    (out / "c.md").write_text("edited by the user")
    with output_run(out, program="test") as run:
        write_text_atomic(out / "a.md", "a2")
    assert not (out / "b.md").exists() and not (out / "worker.png").exists()  # stale, unchanged: removed
    assert (out / "c.md").exists() and (out / "user.txt").exists()  # changed since / never ours: kept
    doc = json.loads((out / MANIFEST_NAME).read_text())
    assert sorted(doc["removed"]) == ["b.md", "worker.png"] and doc["stale"] == ["c.md"]
    assert run.removed and [e["name"] for e in doc["files"]] == ["a.md"]
    # without replace (study): the earlier entries stay
    with output_run(out, program="test", replace=False):
        write_text_atomic(out / "d.md", "d")
    doc = json.loads((out / MANIFEST_NAME).read_text())
    assert [e["name"] for e in doc["files"]] == ["d.md", "a.md"]


@pytest.mark.parametrize("manifest", ["[1,2,3]", "{", "[" * 100000, '{"files": [{"name": "../victim", "sha256": 1}]}',
                                      '{"files": [{"name": "/etc/passwd"}]}', '{"files": "x"}'])
def test_hostile_manifest_removes_nothing_outside(tmp_path, victim, manifest):
    out = tmp_path / "r"
    out.mkdir()
    (out / MANIFEST_NAME).write_text(manifest)
    with output_run(out):
        write_text_atomic(out / "a.md", "a")
    assert victim.read_text() == "keep me"
    assert [e["name"] for e in json.loads((out / MANIFEST_NAME).read_text())["files"]] == ["a.md"]


def test_manifest_fifo_does_not_hang(tmp_path):
    out = tmp_path / "r"
    out.mkdir()
    os.mkfifo(out / MANIFEST_NAME)
    with output_run(out):
        write_text_atomic(out / "a.md", "a")
    assert (out / MANIFEST_NAME).is_file()


def test_concurrent_run_is_refused(tmp_path):
    out = tmp_path / "r"
    out.mkdir()
    with output_run(out):
        with pytest.raises(ValueError, match="another rpcsym run"):
            with output_run(out):
                pass


def test_study_through_planted_links_and_locked(capsys, tmp_path, victim):
    """The issue's reproducer: ``ln -s ~/victim D/lock.json; rpcsym study lock --out D`` overwrote the victim."""
    out = tmp_path / "D"
    out.mkdir()
    for name in ("lock.json", "lock_bode.csv", "lock_critical_gain.csv", "study_lock.png", MANIFEST_NAME):
        (out / name).symlink_to(victim)
    rc, _, err = cli(capsys, "study", "lock", "--out", out, "--n", 40, "--no-progress")
    assert rc == 0, err
    assert victim.read_text() == "keep me"
    assert not any(p.is_symlink() for p in out.iterdir())
    written = [e["name"] for e in json.loads((out / MANIFEST_NAME).read_text())["files"]]
    assert {"lock.json", "lock_bode.csv", "lock_critical_gain.csv", "lock_branches.csv", "study_lock.png"} <= set(written)
    with folder_lock(out):
        rc, _, err = cli(capsys, "study", "lock", "--out", out, "--n", 40, "--no-progress")
    assert rc == 2 and err.count("\n") == 1 and "another rpcsym run" in err


def test_params_to_toml_and_calibrate_write_do_not_follow_links(tmp_path, victim):
    import rpcsym
    from rpcsym.analysis import calibrate

    p = tmp_path / "p.toml"
    p.symlink_to(victim)
    rpcsym.bo105().to_toml(p)
    assert victim.read_text() == "keep me" and not p.is_symlink()
    assert rpcsym.Params.from_toml(p) == rpcsym.bo105()
    src = tmp_path / "src.toml"
    rpcsym.bo105().to_toml(src)
    q = tmp_path / "q.toml"
    q.symlink_to(victim)
    res = type("R", (), {"params": rpcsym.bo105()})()
    calibrate.write_data_file(res, q, source=src)
    assert victim.read_text() == "keep me" and not q.is_symlink()


def test_report_writes_are_atomic_hunks():
    """Every file write of the report, the studies, calibrate and Params.to_toml goes through the atomic
    writers (a source check: no plain open-for-writing is left)."""
    import inspect

    from rpcsym.analysis import calibrate
    from rpcsym.model import modes
    from rpcsym.parameters import values
    from rpcsym.presentation import figures, report
    from rpcsym.studies import cases

    for mod in (report, cases, calibrate, values, modes, figures):
        text = inspect.getsource(mod)
        for bad in ('.open("w"', ".write_text(", 'open(path, "w"', ".savefig(Path(", "fig.savefig(path"):
            assert bad not in text, (mod.__name__, bad)
    assert outputs.LOCK_NAME and "output_run(" in inspect.getsource(report.write_report)
