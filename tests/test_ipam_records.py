"""Paper 004's patient records in SQLite (bilateral_env/ipam/records.py) and ``bilateral-bench records``:
exact round trips, foreign keys, all-or-nothing writes, the schema version, bit-equal replays, the CLI."""

from __future__ import annotations

import dataclasses
import json
import math
import sqlite3

import numpy as np
import pytest

from benchmarks import cli
from bilateral_env.config import UserError
from bilateral_env.ipam import records
from bilateral_env.ipam.env import IpamEnv, table_iv_action
from bilateral_env.ipam.episode import run_fixed, tracking_errors
from bilateral_env.ipam.movement import Movement
from bilateral_env.ipam.physics import default_config
from bilateral_env.ipam.records import Assistance, Measures, Patient, RecordsError, RecordStore, Session


@pytest.fixture(scope="module")
def short_movement() -> Movement:
    """The first second of the committed hand-to-mouth recording (10 env steps)."""
    rec = Movement.load()
    return Movement("hand_to_mouth_first_1s", rec.rate, rec.q[:51].copy(), rec.source)


def _count(store: RecordStore, table: str) -> int:
    return store.connection.execute(f"SELECT count(*) FROM {table}").fetchone()[0]


def _measures(rng, **changes) -> Measures:
    rms = rng.uniform(0.1, 5.0, 6)
    fields = {"rms_error": rms, "max_abs_error": rms * rng.uniform(1.0, 3.0, 6), "steps": 37, "duration": 3.702,
              "peak_shoulder_flexion": 59.0 + rng.random(), "peak_elbow_flexion": 131.0 + rng.random(),
              "stop_kind": "soft_stop", "stop_reason": "orthosis force 151.2 N > 150 N", "stop_time": 3.702}
    return Measures(**(fields | changes))


def _filled(tmp_path, rng) -> tuple[RecordStore, dict]:
    store = RecordStore(tmp_path / "r.db", create=True)
    patient_id = store.add_patient(Patient("alice", "P05F", "left hemiparesis; Fugl-Meyer 9/60"))
    # samples with full float64 mantissas, subnormal and negative zero: the bytes must come back
    q = rng.normal(0, 1, (7, 6)) * np.array([0.01, 0.01, 1, 1, 1, 1])
    q[0, 0], q[1, 1] = 5e-324, -0.0
    movement = Movement("reach", 50.0, q, "scripted therapist, test")
    movement_id = store.add_movement(movement, patient_id)
    assistance = Assistance("therapist's own", rng.uniform(1, 100, 6), np.r_[0.0, rng.uniform(1, 1e4, 5)])
    assistance_id = store.add_assistance(assistance)
    session = Session(patient_id, movement_id, assistance_id, 7, (0.2618, 0.20944, 0.2013), _measures(rng),
                      "2026-01-02T03:04:05+00:00")
    session_id = store.add_session(session)
    return store, {"patient": (patient_id, store.patient(patient_id)), "movement": (movement_id, movement),
                   "assistance": (assistance_id, assistance), "session": (session_id, session),
                   "patient_in": Patient("alice", "P05F", "left hemiparesis; Fugl-Meyer 9/60")}


def test_every_record_kind_round_trips_exactly(tmp_path):
    store, made = _filled(tmp_path, np.random.default_rng(0))
    store.close()
    with RecordStore(tmp_path / "r.db") as again:   # from the file, not from a cache
        patient_id, _ = made["patient"]
        assert again.patient(patient_id) == made["patient_in"]
        assert again.patient_id("alice") == patient_id

        movement_id, movement = made["movement"]
        back = again.movement(movement_id)
        assert (back.name, back.rate, back.source) == (movement.name, movement.rate, movement.source)
        assert back.q.dtype == np.float64 and back.q.tobytes() == movement.q.tobytes()   # bit-equal
        assert again.find_movement(movement) == movement_id
        assert again.find_movement(Movement("reach", 50.0, movement.q + 1e-15, movement.source)) is None

        assistance_id, assistance = made["assistance"]
        got = again.assistance(assistance_id)
        assert got.name == assistance.name and got.table_iv_case is None
        assert got.damping.tobytes() == assistance.damping.tobytes()
        assert got.stiffness.tobytes() == assistance.stiffness.tobytes()
        assert again.find_assistance(assistance) == assistance_id

        session_id, session = made["session"]
        stored = again.session(session_id)
        assert stored.measures.same_as(session.measures)
        assert stored.measures.rms_error.tobytes() == session.measures.rms_error.tobytes()
        for name in ("patient_id", "movement_id", "assistance_id", "seed", "calibration", "started"):
            assert getattr(stored, name) == getattr(session, name), name

        case = Assistance.table_iv(default_config(), 3)
        case_id = again.add_assistance(case)
        assert again.assistance(case_id).table_iv_case == 3
        assert again.assistance(case_id).stiffness[5] == pytest.approx(0.1 * 3 * 180 / math.pi)


def test_unknown_ids_and_foreign_keys_are_refused(tmp_path):
    store, made = _filled(tmp_path, np.random.default_rng(1))
    _, session = made["session"]
    for field, what in (("patient_id", "patient"), ("movement_id", "movement"), ("assistance_id", "assistance")):
        bad = Session(**{**session.__dict__, field: 99})
        with pytest.raises(RecordsError, match=f"no {what}.* with id 99"):
            store.add_session(bad)
    with pytest.raises(RecordsError, match="no session with id 99"):
        store.session(99)
    with pytest.raises(RecordsError, match="no patient named 'bob'"):
        store.patient_id("bob")
    # beneath the store's own checks, SQLite's foreign keys are on for the connection
    with pytest.raises(sqlite3.IntegrityError, match="FOREIGN KEY"), store.connection as con:
        con.execute("INSERT INTO movements (name, rate, n_samples, samples, source, patient_id, created) "
                    "VALUES ('x', 50, 2, zeroblob(96), '', 99, '')")
    assert _count(store, "sessions") == 1 and _count(store, "movements") == 1


def test_a_write_failing_midway_leaves_no_row(tmp_path):
    """A NaN measure is refused as it is written, after the session row: the whole record is rolled back."""
    store, made = _filled(tmp_path, np.random.default_rng(2))
    _, session = made["session"]
    rms = session.measures.rms_error.copy()
    rms[3] = np.nan
    statements = []
    store.connection.set_trace_callback(statements.append)
    with pytest.raises(RecordsError, match=r"rms_error\[theta4\] must be finite"):
        store.add_session(dataclasses.replace(session, measures=dataclasses.replace(session.measures, rms_error=rms)))
    store.connection.set_trace_callback(None)
    written = [s for s in statements if s.startswith("INSERT")]
    assert written[0].startswith("INSERT INTO sessions") and len(written) == 4   # session + measures d1..theta3
    assert statements[-1] == "ROLLBACK"
    assert _count(store, "sessions") == 1 and _count(store, "session_measures") == 6   # the earlier record only
    # a value only the schema's CHECKs catch (max abs below RMS) is refused too, after the session row
    small_max = dataclasses.replace(session.measures, max_abs_error=session.measures.rms_error / 2)
    with pytest.raises(RecordsError, match="CHECK constraint failed: max_abs_error >= rms_error"):
        store.add_session(dataclasses.replace(session, measures=small_max))
    assert _count(store, "sessions") == 1 and _count(store, "session_measures") == 6
    with pytest.raises(RecordsError, match=r"damping\[d2\] must be finite"):
        Assistance("x", [1, np.nan, 1, 1, 1, 1], np.ones(6))
    with pytest.raises(RecordsError, match="damping must be > 0"):
        Assistance("x", [1, 0, 1, 1, 1, 1], np.ones(6))


def test_only_a_records_database_of_this_or_an_older_schema_opens(tmp_path):
    path = tmp_path / "r.db"
    RecordStore(path, create=True).close()
    with sqlite3.connect(path) as con:
        assert con.execute("PRAGMA user_version").fetchone()[0] == records.SCHEMA_VERSION
        con.execute(f"PRAGMA user_version = {records.SCHEMA_VERSION + 1}")
    with pytest.raises(RecordsError, match=f"schema version {records.SCHEMA_VERSION + 1} is newer than this code"):
        RecordStore(path)
    assert issubclass(RecordsError, UserError)

    text = tmp_path / "notes.db"
    text.write_text("patient: alice\n" * 100)
    with pytest.raises(RecordsError, match="not a records database"):
        RecordStore(text)
    other = tmp_path / "other.db"
    with sqlite3.connect(other) as con:
        con.execute("CREATE TABLE patients (id INTEGER)")
    with pytest.raises(RecordsError, match="not a records database.*application_id 0x0"):
        RecordStore(other, create=True)
    with pytest.raises(RecordsError, match="no such records database"):
        RecordStore(tmp_path / "missing.db")
    assert not (tmp_path / "missing.db").exists()


def test_replay_reproduces_the_stored_measures_bit_for_bit(tmp_path, short_movement):
    cfg = default_config()
    store = RecordStore(tmp_path / "r.db", create=True)
    patient_id = store.add_patient(Patient("alice", "P05F"))
    movement_id = store.add_movement(short_movement)
    case_ids = {case: store.add_assistance(Assistance.table_iv(cfg, case)) for case in (1, 2)}
    session_id = records.record_session(store, patient_id, movement_id, case_ids[2], seed=3)
    stored, replayed, calibration = records.replay_session(store, session_id)
    assert replayed.same_as(stored.measures) and calibration == stored.calibration
    assert stored.measures.steps == 10 and stored.measures.stop_kind is None and stored.measures.duration == 1.0

    # What was stored is the Table IV report's rollout (env.table_iv_action, episode.run_fixed) on that arm.
    env = IpamEnv(subject="P05F", movement=short_movement)
    episode = run_fixed(env, table_iv_action(cfg, 2), seed=3)
    rms, max_abs = tracking_errors(episode.q_true, episode.q_prescribed)
    assert np.array_equal(rms, stored.measures.rms_error) and np.array_equal(max_abs, stored.measures.max_abs_error)
    assert calibration == (env.physics.arm.upper_arm, env.physics.arm.upper_orthosis, env.physics.arm.forearm_orthosis)

    # The replay ran the stored assistance: Table IV case 1 (high shoulder assistance) tracks theta4 better.
    case1 = records.replay_session(store, records.record_session(store, patient_id, movement_id, case_ids[1]))[1]
    assert case1.rms_error[3] < 0.7 * stored.measures.rms_error[3]


def test_cli_add_list_show_replay(tmp_path, short_movement, capsys):
    db, yaml_file, out = tmp_path / "r.db", tmp_path / "short.yaml", tmp_path / "replay"
    yaml_file.write_text(short_movement.to_yaml())
    run = lambda *argv: cli.main(["records", "--db", str(db), *argv])   # noqa: E731

    assert run("list") == cli.EXIT_USER_ERROR
    assert "no such records database" in capsys.readouterr().err and not db.exists()
    assert run("add-patient", "--name", "alice", "--arm", "P05F", "--notes", "left side") == 0
    assert run("add-patient", "--name", "bob", "--arm", "nobody") == cli.EXIT_USER_ERROR
    assert "P05F" in capsys.readouterr().err.splitlines()[-1]
    assert run("add-session", "--patient", "alice", "--case", "2", "--movement-file", str(yaml_file)) == 0
    capsys.readouterr()

    assert run("list", "patients") == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["id", "name", "arm", "notes", "created"] and lines[1].split()[:5] == [
        "1", "alice", "P05F", "left", "side"] and len(lines) == 2
    assert run("list", "sessions") == 0
    lines = capsys.readouterr().out.splitlines()
    with RecordStore(db) as store:
        stored = store.session(1).measures
    assert lines[0].split()[-2:] == ["rms_theta4_deg", "rms_theta6_deg"]
    assert lines[1].split()[-2:] == [f"{stored.rms_error[3]:.4f}", f"{stored.rms_error[5]:.4f}"]

    assert run("show", "1") == 0
    shown = capsys.readouterr().out
    assert "Table IV case 2" in shown and "calibration L_u1 0.2618 m" in shown
    theta4 = [line.split() for line in shown.splitlines() if line.startswith("theta4")]
    assert theta4[0][1:3] == ["14.3239", "17.1887"]     # c, k (N m s/rad, N m/rad): k at 10 % of 171.89
    assert theta4[1][1:] == ["deg", f"{stored.rms_error[3]:.4f}", f"{stored.max_abs_error[3]:.4f}"]

    assert run("replay", "1", "--out", str(out)) == 0
    assert "bit-equal to the stored ones" in capsys.readouterr().out
    result = json.loads((out / "replay.json").read_text())
    assert result["bit_equal"] and result["stored"] == result["replay"]
    assert result["stored"]["rms_error"] == stored.rms_error.tolist()

    assert run("show", "9") == cli.EXIT_USER_ERROR
    assert capsys.readouterr().err == f"bilateral-bench records: error: no session with id 9 in {db}\n"
