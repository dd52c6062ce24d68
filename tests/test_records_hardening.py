"""Issue 23: what the records and the iPAM commands still let through. Junk names are refused, a name
of digits is a name, ids and seeds stay in SQLite's range, a read-only file or a bad movement file is
one line, a failed or raced session leaves no extra rows, and a file killed mid-write stays whole."""

from __future__ import annotations

import multiprocessing
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from benchmarks import cli
from bilateral_env.ipam import records
from bilateral_env.ipam.movement import Movement
from bilateral_env.ipam.records import Assistance, Measures, Patient, RecordsError, RecordStore, Session

REPO = Path(__file__).resolve().parent.parent
BIG = str(2**63)   # one past SQLite's INTEGER maximum


def _one_line(capsys, command="records") -> str:
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith(f"bilateral-bench {command}: error: "), err
    return err


@pytest.fixture
def db(tmp_path):
    path = tmp_path / "r.db"
    assert cli.main(["records", "--db", str(path), "add-patient", "--name", "ann", "--arm", "P05F"]) == 0
    return path


@pytest.mark.parametrize("name, says", [("   ", "blank"), ("x" * 101, "101 characters"),
                                        ("\x1b[31mred", "control"), ("tab\there", "control"),
                                        ("zero\u200bwidth", "format")])
def test_junk_names_are_refused_before_the_file_is_made(tmp_path, capsys, name, says):
    path = tmp_path / "r.db"
    assert cli.main(["records", "--db", str(path), "add-patient", "--name", name, "--arm", "P05F"]) == 2
    assert says in _one_line(capsys) and not path.exists()


@pytest.mark.parametrize("argv, says", [
    (["add-session", "--patient", "²", "--case", "1"], "no patient named '²'"),
    (["add-session", "--patient", "ann", "--case", "1", "--seed", "-5"], "--seed must lie in [0,"),
    (["add-session", "--patient", "ann", "--case", "1", "--seed", BIG], "--seed must lie in [0,"),
    (["add-session", "--patient-id", BIG, "--case", "1"], "--patient-id must lie in [1,"),
    (["add-session", "--patient-id", "7", "--case", "1"], "no patient with id 7"),
    (["show", BIG], "session id must lie in [1,"),
    (["replay", "0"], "session id must lie in [1,"),
])
def test_bad_ids_and_seeds_are_one_line(db, capsys, argv, says):
    before = db.read_bytes()
    assert cli.main(["records", "--db", str(db), *argv]) == 2
    assert says in _one_line(capsys)
    assert db.read_bytes() == before


def test_malformed_movement_file_is_one_line(db, tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n  rate: 50\n")
    assert cli.main(["records", "--db", str(db), "add-session", "--patient", "ann", "--case", "1",
                     "--movement-file", str(bad)]) == 2
    assert "not a movement file" in _one_line(capsys)
    bad.write_text("name: x\nrate: 50\n")   # valid YAML, not a movement
    assert cli.main(["ipam-report", "--out", str(tmp_path / "rep"), "--movement-file", str(bad)]) == 2
    assert "not a movement file: movement: keys must be" in _one_line(capsys, "ipam-report")


@pytest.mark.parametrize("env_id", ["Bogus-v0", "BilateralActive-v1"])
def test_ipam_report_refuses_a_non_ipam_id(tmp_path, capsys, env_id):
    assert cli.main(["ipam-report", "--out", str(tmp_path / "rep"), "--env-id", env_id]) == 2
    assert "is not an iPAM env id" in _one_line(capsys, "ipam-report") and not (tmp_path / "rep").exists()


@pytest.fixture
def read_only(db):
    """The database file made read-only: chmod for a user, the immutable attribute for root (who writes
    any file whatever its mode)."""
    if os.geteuid() == 0:
        if subprocess.run(["chattr", "+i", str(db)], capture_output=True).returncode != 0:
            pytest.skip("chattr +i is not available here")
        yield db
        subprocess.run(["chattr", "-i", str(db)], check=True)
    else:
        os.chmod(db, 0o444)
        yield db


@pytest.mark.parametrize("argv", [["add-patient", "--name", "bo", "--arm", "P05F"],
                                  ["add-session", "--patient", "ann", "--case", "1"]])
def test_read_only_database_is_one_line(read_only, capsys, argv):
    before = read_only.read_bytes()
    assert cli.main(["records", "--db", str(read_only), *argv]) == 2
    err = _one_line(capsys)
    assert "cannot write the records database" in err and "readonly" in err
    assert read_only.read_bytes() == before


def test_a_patient_named_5_is_not_shadowed_by_id_5(tmp_path, capsys):
    path = tmp_path / "r.db"
    with RecordStore(path, create=True) as store:
        ids = [store.add_patient(Patient(name, "P05F")) for name in ("a", "b", "c", "d", "e", "5")]
    assert ids == [1, 2, 3, 4, 5, 6]
    with RecordStore(path) as store:
        assert store.patient_id("5") == 6
        with pytest.raises(RecordsError, match=r"no patient named '3'.*--patient-id"):
            store.patient_id("3")


def _measures() -> Measures:
    return Measures(np.full(6, 1.0), np.full(6, 2.0), 10, 1.0, 50.0, 120.0)


def _movement(tag: int = 0) -> Movement:
    q = np.zeros((5, 6))
    q[:, 3] = np.linspace(0.0, 0.1 + tag, 5)
    return Movement(f"reach{tag}", 50.0, q, "test")


def test_a_failed_session_stores_nothing(tmp_path):
    """The run fails (gains outside the action's range) after the movement and assistance were known:
    no movement, assistance or session row remains."""
    with RecordStore(tmp_path / "r.db", create=True) as store:
        patient_id = store.add_patient(Patient("ann", "P05F"))
        too_soft = Assistance("too soft", np.full(6, 1e-3), np.zeros(6))
        with pytest.raises(RecordsError, match="outside the action's range"):
            records.run_session(store, patient_id, _movement(), too_soft)
        counts = [store.connection.execute(f"SELECT count(*) FROM {t}").fetchone()[0] for t in records.TABLES]
    assert counts == [1, 0, 0, 0, 0, 0]


def _racer(path, barrier, n):
    with RecordStore(path) as store:
        barrier.wait()
        for _ in range(n):
            store.store_session(Session(1, 0, 0, 0, (0.3, 0.24, 0.2), _measures()), _movement(),
                                Assistance("same", np.ones(6), np.ones(6)))


def test_racing_writers_store_one_movement(tmp_path):
    path = tmp_path / "r.db"
    with RecordStore(path, create=True) as store:
        store.add_patient(Patient("ann", "P05F"))
    ctx = multiprocessing.get_context("spawn")
    barrier = ctx.Barrier(4)
    procs = [ctx.Process(target=_racer, args=(path, barrier, 5)) for _ in range(4)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    with RecordStore(path) as store:
        count = lambda t: store.connection.execute(f"SELECT count(*) FROM {t}").fetchone()[0]  # noqa: E731
        assert (count("movements"), count("assistance"), count("sessions")) == (1, 1, 20)


def test_the_unique_index_refuses_a_duplicate_movement(tmp_path):
    with RecordStore(tmp_path / "r.db", create=True) as store:
        first = store.add_movement(_movement())
        with pytest.raises(RecordsError, match=f"already \\(id {first}\\)"):
            store.add_movement(_movement())


def _as_version_1(path, duplicate: bool) -> None:
    con = sqlite3.connect(path)
    con.execute("DROP INDEX movements_identity")
    if duplicate:
        con.execute("INSERT INTO movements (name, rate, n_samples, samples, source, created) SELECT name, rate, "
                    "n_samples, samples, source, created FROM movements")
    con.execute("PRAGMA user_version = 1")
    con.commit()
    con.close()


def test_version_1_files_migrate_or_name_their_duplicates(tmp_path):
    for duplicate in (False, True):
        path = tmp_path / f"v1_{duplicate}.db"
        with RecordStore(path, create=True) as store:
            store.add_movement(_movement())
        _as_version_1(path, duplicate)
        if duplicate:
            with pytest.raises(RecordsError, match=r"duplicate movement rows \(ids 1,2\)"):
                RecordStore(path)
            continue
        with RecordStore(path) as store:
            assert store.connection.execute("PRAGMA user_version").fetchone()[0] == records.SCHEMA_VERSION == 2
            with pytest.raises(RecordsError, match="already"):
                store.add_movement(_movement())


WRITER = """
import sys, numpy as np
sys.path.insert(0, sys.argv[2])
from bilateral_env.ipam.records import RecordStore, Session, Measures, Assistance
from bilateral_env.ipam.movement import Movement
store = RecordStore(sys.argv[1])
m = Measures(np.full(6, 1.0), np.full(6, 2.0), 10, 1.0, 50.0, 120.0)
for i in range(10**9):
    q = np.zeros((50, 6)); q[:, 3] = i
    store.store_session(Session(1, 0, 0, i, (0.3, 0.24, 0.2), m), Movement(f"m{i}", 50.0, q, "kill test"),
                        Assistance(f"a{i}", np.ones(6), np.ones(6)))
"""


def test_sigkill_mid_session_leaves_a_whole_database(tmp_path):
    path = tmp_path / "r.db"
    with RecordStore(path, create=True) as store:
        store.add_patient(Patient("ann", "P05F"))
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path), str(REPO)])
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            with sqlite3.connect(path, timeout=10) as con:
                if con.execute("SELECT count(*) FROM sessions").fetchone()[0] >= 20:
                    break
            time.sleep(0.05)
        else:
            pytest.fail("the writer stored no 20 sessions in 60 s")
        os.kill(proc.pid, signal.SIGKILL)   # mid-write: it writes without pause
    finally:
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL
    con = sqlite3.connect(path)
    assert con.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
    n_sessions = con.execute("SELECT count(*) FROM sessions").fetchone()[0]
    counts = con.execute("SELECT (SELECT count(*) FROM movements), (SELECT count(*) FROM assistance), "
                         "(SELECT count(*) FROM assistance_gains), (SELECT count(*) FROM session_measures)").fetchone()
    assert counts == (n_sessions, n_sessions, 6 * n_sessions, 6 * n_sessions)   # whole sessions only
    con.close()
    with RecordStore(path) as store:   # and it opens as a records database
        assert store.session(n_sessions).seed == n_sessions - 1
