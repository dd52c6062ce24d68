"""The patients' records of 004 II.A.1 and III.A in SQLite: patients, movements, assistance settings,
sessions and their performance measures, stored and reloaded in later sessions.

004: "The system must store patient data (including prescribed exercise tasks) and reload these in
subsequent sessions"; the therapist interface stores "patient records (e.g., movement trajectories,
assistance settings, and performance measures)". Here:

- ``patients``: a pseudonymous name, the arm (the anthropometry key: subjects.yaml id or ipam.yaml's
  percentile arm), notes.
- ``movements``: a movement in arm coordinates (movement.Movement): samples as float64 bytes (n, 6),
  m and rad, bit-exact; its rate and provenance; optionally the patient it was recorded on.
- ``assistance`` and ``assistance_gains``: eq. 5's per-joint damping c and stiffness k, SI (N s/m, N/m
  for d1, d2; N m s/rad, N m/rad for theta3-theta6), and the Table IV case they are, if any.
- ``sessions`` and ``session_measures``: who did which movement with which assistance, when, with which
  seed and calibration (L_u1, L_u2, L_l, 004 IV.A.4: measured at each session), and what was achieved
  (episode.py's measures: per-joint RMS and max abs tracking error in mm and deg, the peaks of 004
  Fig. 6's shoulder and elbow flexion, the safety stop if any, the duration of movement run).

Every write is one transaction, begun IMMEDIATE (it takes the write lock first, so two writers that
find-then-insert the same movement serialise, and a UNIQUE index refuses a duplicate besides); a
session is stored after its simulation, movement, assistance and session rows in one transaction, so
a failed run leaves no rows. Foreign keys are on; queries are parameterised. The file carries
``PRAGMA application_id`` (so another SQLite file is refused as "not a records database") and
``PRAGMA user_version`` (the schema version; a newer one is refused, as this code cannot know what it
would break; version 1 files are migrated to 2, the movements' UNIQUE index, unless they already hold
duplicates, which are named). Errors in what the user gave
(unknown ids, bad values, a wrong file) raise :class:`RecordsError`, a ``UserError``.
"""

from __future__ import annotations

import dataclasses
import math
import sqlite3
import unicodedata
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ..config import UserError
from .arm_model import JOINTS, N_JOINTS
from .episode import ERROR_UNITS
from .movement import Movement

SCHEMA_VERSION = 2   # 2: movements UNIQUE (name, rate, samples, source)
SQLITE_INT_MAX = 2**63 - 1   # SQLite's INTEGER range, which ids and seeds are stored in
MAX_NAME_LENGTH, MAX_NOTES_LENGTH = 100, 2000   # characters: a name is a row of ``list patients``
APPLICATION_ID = int.from_bytes(b"iPAM", "big")   # PRAGMA application_id of a records file
SAMPLE_DTYPE = np.dtype("<f8")                     # movement samples: little-endian float64, C order

_JOINT_CHECK = "joint IN (" + ", ".join(f"'{j}'" for j in JOINTS) + ")"
SCHEMA = f"""
CREATE TABLE patients (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE CHECK (length(name) > 0),
    arm TEXT NOT NULL CHECK (length(arm) > 0),
    notes TEXT NOT NULL,
    created TEXT NOT NULL
);
CREATE TABLE movements (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL,
    rate REAL NOT NULL CHECK (rate > 0),
    n_samples INTEGER NOT NULL CHECK (n_samples >= 2),
    samples BLOB NOT NULL CHECK (length(samples) = n_samples * {N_JOINTS * SAMPLE_DTYPE.itemsize}),
    source TEXT NOT NULL,
    patient_id INTEGER REFERENCES patients(id),
    created TEXT NOT NULL
);
CREATE TABLE assistance (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL,
    table_iv_case INTEGER CHECK (table_iv_case IN (1, 2, 3)),
    created TEXT NOT NULL
);
CREATE TABLE assistance_gains (
    assistance_id INTEGER NOT NULL REFERENCES assistance(id) ON DELETE CASCADE,
    joint_index INTEGER NOT NULL CHECK (joint_index BETWEEN 0 AND {N_JOINTS - 1}),
    joint TEXT NOT NULL CHECK ({_JOINT_CHECK}),
    damping REAL NOT NULL CHECK (damping > 0),
    stiffness REAL NOT NULL CHECK (stiffness >= 0),
    PRIMARY KEY (assistance_id, joint_index)
);
CREATE TABLE sessions (
    id INTEGER PRIMARY KEY,
    patient_id INTEGER NOT NULL REFERENCES patients(id),
    movement_id INTEGER NOT NULL REFERENCES movements(id),
    assistance_id INTEGER NOT NULL REFERENCES assistance(id),
    started TEXT NOT NULL,
    seed INTEGER NOT NULL,
    upper_arm REAL NOT NULL CHECK (upper_arm > 0),
    upper_orthosis REAL NOT NULL CHECK (upper_orthosis > 0),
    forearm_orthosis REAL NOT NULL CHECK (forearm_orthosis > 0),
    steps INTEGER NOT NULL CHECK (steps >= 0),
    duration REAL NOT NULL CHECK (duration >= 0),
    peak_shoulder_flexion REAL NOT NULL,
    peak_elbow_flexion REAL NOT NULL,
    stop_kind TEXT,
    stop_reason TEXT,
    stop_time REAL,
    CHECK ((stop_kind IS NULL) = (stop_time IS NULL))
);
CREATE TABLE session_measures (
    session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    joint_index INTEGER NOT NULL CHECK (joint_index BETWEEN 0 AND {N_JOINTS - 1}),
    joint TEXT NOT NULL CHECK ({_JOINT_CHECK}),
    unit TEXT NOT NULL CHECK (unit IN ('mm', 'deg')),
    rms_error REAL NOT NULL CHECK (rms_error >= 0),
    max_abs_error REAL NOT NULL CHECK (max_abs_error >= rms_error),
    PRIMARY KEY (session_id, joint_index)
);
"""
MOVEMENT_IDENTITY = "CREATE UNIQUE INDEX movements_identity ON movements (name, rate, samples, source);"
SCHEMA += MOVEMENT_IDENTITY
TABLES = ("patients", "movements", "assistance", "assistance_gains", "sessions", "session_measures")


class RecordsError(UserError):
    """A records database, id or value the user gave is wrong; the message says which."""


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _finite(name: str, value) -> float:
    """A finite float, or RecordsError naming the value (SQLite would store NaN as NULL)."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise RecordsError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise RecordsError(f"{name} must be finite, got {out!r}")
    return out


def _text(what: str, value, max_length: int, blank_ok: bool = False) -> str:
    """A string of at most ``max_length`` characters with no control or format characters (ANSI escapes
    start with one, and the CLI prints these fields to a terminal); not blank unless ``blank_ok``."""
    if not isinstance(value, str):
        raise RecordsError(f"{what} must be a string, got {value!r}")
    if not blank_ok and not value.strip():
        raise RecordsError(f"{what} must not be empty or blank, got {value!r}")
    if len(value) > max_length:
        raise RecordsError(f"{what} is {len(value)} characters long; at most {max_length}")
    if bad := sorted({c for c in value if unicodedata.category(c) in ("Cc", "Cf")}):
        raise RecordsError(f"{what} holds control or format characters {[hex(ord(c)) for c in bad]}")
    return value


def sqlite_int(what: str, value, lo: int) -> int:
    """An integer in [lo, SQLite's INTEGER maximum]: ids (lo 1) and seeds (lo 0)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise RecordsError(f"{what} must be an integer, got {value!r}")
    if not lo <= int(value) <= SQLITE_INT_MAX:
        raise RecordsError(f"{what} must lie in [{lo}, {SQLITE_INT_MAX}] (SQLite's integers), got {value}")
    return int(value)


def _joint_array(name: str, values) -> np.ndarray:
    a = np.array(values, dtype=float)
    if a.shape != (N_JOINTS,):
        raise RecordsError(f"{name} needs {N_JOINTS} values (one per joint {', '.join(JOINTS)}), got shape {a.shape}")
    for joint, v in zip(JOINTS, a):
        _finite(f"{name}[{joint}]", v)
    a.flags.writeable = False
    return a


# ------------------------------------------------------------------------------------------------ records
@dataclass(frozen=True)
class Patient:
    name: str
    arm: str          # anthropometry key: subjects.yaml id, or ipam.yaml's percentile arm (P05F, P95M)
    notes: str = ""

    def __post_init__(self) -> None:
        _text("patient name", self.name, MAX_NAME_LENGTH)
        _text("patient arm", self.arm, MAX_NAME_LENGTH)
        _text("patient notes", self.notes, MAX_NOTES_LENGTH, blank_ok=True)


@dataclass(frozen=True)
class Assistance:
    """Eq. 5's gains per joint (SI) and the Table IV case they are (None: the therapist's own)."""

    name: str
    damping: np.ndarray
    stiffness: np.ndarray
    table_iv_case: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "damping", _joint_array("damping", self.damping))
        object.__setattr__(self, "stiffness", _joint_array("stiffness", self.stiffness))
        if np.any(self.damping <= 0) or np.any(self.stiffness < 0):
            raise RecordsError(f"assistance {self.name!r}: damping must be > 0 and stiffness >= 0 per joint")
        if self.table_iv_case not in (None, 1, 2, 3):
            raise RecordsError(f"table_iv_case must be 1, 2, 3 or None, got {self.table_iv_case!r}")

    @classmethod
    def table_iv(cls, cfg, case: int) -> Assistance:
        """004 Table IV's test case ``case`` (control.case_assistance) with ipam.yaml's high values."""
        from .control import case_assistance

        try:
            c, k = cfg.assistance.table_iv(case_assistance(case))
        except ValueError as exc:
            raise RecordsError(str(exc)) from None
        return cls(f"Table IV case {case}", c, k, case)


@dataclass(frozen=True)
class Measures:
    """What a session achieved (episode.py): errors per joint in mm (d1, d2) and deg; peaks in deg."""

    rms_error: np.ndarray
    max_abs_error: np.ndarray
    steps: int
    duration: float                   # s of movement run
    peak_shoulder_flexion: float      # deg, 004 Fig. 6's horizontal axis
    peak_elbow_flexion: float         # deg, its vertical axis
    stop_kind: str | None = None      # watchdog.MODES name of a completed stop; None: the movement completed
    stop_reason: str | None = None
    stop_time: float | None = None

    def __post_init__(self) -> None:
        # Arrays only shaped here: their values are checked as they are written (RecordStore.add_session),
        # inside the session's transaction.
        for name in ("rms_error", "max_abs_error"):
            a = np.array(getattr(self, name), dtype=float)
            if a.shape != (N_JOINTS,):
                raise RecordsError(f"{name} needs {N_JOINTS} values, got shape {a.shape}")
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    @classmethod
    def of(cls, episode) -> Measures:
        from .arm_model import clinical_degrees
        from .episode import tracking_errors

        rms, max_abs = tracking_errors(episode.q_true, episode.q_prescribed)
        shoulder, elbow = clinical_degrees(episode.q_true)
        stop = episode.stop or {}
        return cls(rms, max_abs, episode.steps, float(episode.duration), float(shoulder.max()), float(elbow.max()),
                   stop.get("kind"), stop.get("reason"), stop.get("time"))

    def same_as(self, other: Measures) -> bool:
        """Bit-equal (the determinism of a replay)."""
        return (np.array_equal(self.rms_error, other.rms_error)
                and np.array_equal(self.max_abs_error, other.max_abs_error)
                and (self.steps, self.duration, self.peak_shoulder_flexion, self.peak_elbow_flexion, self.stop_kind,
                     self.stop_reason, self.stop_time)
                == (other.steps, other.duration, other.peak_shoulder_flexion, other.peak_elbow_flexion,
                    other.stop_kind, other.stop_reason, other.stop_time))


@dataclass(frozen=True)
class Session:
    patient_id: int
    movement_id: int
    assistance_id: int
    seed: int
    calibration: tuple[float, float, float]    # L_u1, L_u2, L_l (m), as 004 IV.A.4 calibrates each session
    measures: Measures
    started: str = field(default_factory=_now)  # ISO 8601, UTC


# ------------------------------------------------------------------------------------------------ store
class RecordStore:
    """The records in one SQLite file. ``RecordStore(path, create=True)`` makes a new file if none is
    there; without ``create`` a missing file is an error (a misspelt --db must not start an empty one)."""

    def __init__(self, path: str | Path, create: bool = False):
        self.path = Path(path)
        if not self.path.exists() and not create:
            raise RecordsError(f"{self.path}: no such records database (create one with add-patient)")
        if self.path.is_dir():
            raise RecordsError(f"{self.path}: is a directory, not a records database")
        try:
            self.connection = sqlite3.connect(self.path)
        except sqlite3.Error as exc:
            raise RecordsError(f"{self.path}: cannot open: {exc}") from None
        try:
            self.connection.execute("PRAGMA foreign_keys = ON")
            self._check_or_create()
        except sqlite3.DatabaseError as exc:   # "file is not a database"
            self.connection.close()
            raise RecordsError(f"{self.path}: not a records database ({exc})") from None
        except RecordsError:
            self.connection.close()
            raise

    def _check_or_create(self) -> None:
        con = self.connection
        app_id = con.execute("PRAGMA application_id").fetchone()[0]
        version = con.execute("PRAGMA user_version").fetchone()[0]
        n_objects = con.execute("SELECT count(*) FROM sqlite_schema").fetchone()[0]
        if app_id == 0 and version == 0 and n_objects == 0:    # a new (empty) file
            with con:
                con.executescript(f"BEGIN; {SCHEMA} PRAGMA application_id = {APPLICATION_ID}; "
                                  f"PRAGMA user_version = {SCHEMA_VERSION}; COMMIT;")
            return
        if app_id != APPLICATION_ID:
            raise RecordsError(f"{self.path}: not a records database (an SQLite file of another application: "
                               f"application_id {app_id:#x}, expected {APPLICATION_ID:#x})")
        if version > SCHEMA_VERSION:
            raise RecordsError(f"{self.path}: records schema version {version} is newer than this code's "
                               f"({SCHEMA_VERSION}); use the newer bilateral-rehab that wrote it")
        if version < 1:   # no schema before 1 has existed: a damaged or hand-made file
            raise RecordsError(f"{self.path}: records schema version {version} is unknown (this code has "
                               f"{SCHEMA_VERSION})")
        present = {row[0] for row in con.execute("SELECT name FROM sqlite_schema WHERE type = 'table'")}
        if missing := [t for t in TABLES if t not in present]:
            raise RecordsError(f"{self.path}: records database lacks tables {missing}")
        if version == 1:
            self._migrate_to_2()

    def _migrate_to_2(self) -> None:
        """Version 1 had no UNIQUE index on movements: add it, unless duplicates are already there."""
        duplicates = self.connection.execute("SELECT group_concat(id) FROM movements GROUP BY name, rate, samples, "
                                             "source HAVING count(*) > 1").fetchall()
        if duplicates:
            raise RecordsError(f"{self.path}: schema version 1 with duplicate movement rows (ids "
                               f"{'; '.join(row[0] for row in duplicates)}); merge them before this version opens it")
        with self._write() as con:
            con.execute(MOVEMENT_IDENTITY)
            con.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")

    @contextmanager
    def _write(self):
        """One write transaction, begun IMMEDIATE (the write lock first); a file that cannot be written
        (read-only, locked past the timeout) is a RecordsError naming it."""
        try:
            with self.connection as con:
                con.execute("BEGIN IMMEDIATE")
                yield con
        except sqlite3.OperationalError as exc:
            raise RecordsError(f"{self.path}: cannot write the records database: {exc}") from None

    def close(self) -> None:
        self.connection.close()

    def __enter__(self) -> RecordStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- patients -------------------------------------------------------------------------------------
    def add_patient(self, patient: Patient) -> int:
        with self._write() as con:
            try:
                cur = con.execute("INSERT INTO patients (name, arm, notes, created) VALUES (?, ?, ?, ?)",
                                  (patient.name, patient.arm, patient.notes, _now()))
            except sqlite3.IntegrityError:   # the only constraint a valid Patient can break: the unique name
                raise RecordsError(f"a patient named {patient.name!r} is already in {self.path}") from None
        return cur.lastrowid

    def patient(self, patient_id: int) -> Patient:
        row = self._one("SELECT name, arm, notes FROM patients WHERE id = ?", patient_id, "patient")
        return Patient(*row)

    def patient_id(self, name: str) -> int:
        """A patient's id from its name (a name of digits is a name: ids are given as ids)."""
        row = self.connection.execute("SELECT id FROM patients WHERE name = ?", (name,)).fetchone()
        if row is None:
            hint = " (a patient id is given as --patient-id)" if str(name).strip().isdecimal() else ""
            raise RecordsError(f"no patient named {name!r} in {self.path}{hint}")
        return row[0]

    # -- movements ------------------------------------------------------------------------------------
    def add_movement(self, movement: Movement, patient_id: int | None = None) -> int:
        with self._write() as con:
            return self._insert_movement(con, movement, patient_id)

    def _insert_movement(self, con, movement: Movement, patient_id: int | None = None) -> int:
        q = np.ascontiguousarray(movement.q, dtype=SAMPLE_DTYPE)
        if patient_id is not None:
            self._require("patients", patient_id, "patient")
        try:
            return con.execute("INSERT INTO movements (name, rate, n_samples, samples, source, patient_id, created) "
                               "VALUES (?, ?, ?, ?, ?, ?, ?)",
                               (movement.name, _finite("movement rate", movement.rate), len(q), q.tobytes(),
                                movement.source, patient_id, _now())).lastrowid
        except sqlite3.IntegrityError:   # movements_identity: this movement is stored already
            raise RecordsError(f"movement {movement.name!r} is in {self.path} already (id "
                               f"{self.find_movement(movement)})") from None

    def movement(self, movement_id: int) -> Movement:
        name, rate, n, blob, source = self._one("SELECT name, rate, n_samples, samples, source FROM movements "
                                                "WHERE id = ?", movement_id, "movement")
        q = np.frombuffer(blob, dtype=SAMPLE_DTYPE).reshape(n, N_JOINTS).astype(float)
        return Movement(name, rate, q, source)

    def find_movement(self, movement: Movement) -> int | None:
        """The id of a stored movement bit-equal to ``movement`` (name, rate, samples, source), if any."""
        blob = np.ascontiguousarray(movement.q, dtype=SAMPLE_DTYPE).tobytes()
        row = self.connection.execute("SELECT id FROM movements WHERE name = ? AND rate = ? AND samples = ? AND "
                                      "source = ? ORDER BY id LIMIT 1",
                                      (movement.name, float(movement.rate), blob, movement.source)).fetchone()
        return None if row is None else row[0]

    # -- assistance -----------------------------------------------------------------------------------
    def add_assistance(self, assistance: Assistance) -> int:
        with self._write() as con:
            return self._insert_assistance(con, assistance)

    def _insert_assistance(self, con, assistance: Assistance) -> int:
        cur = con.execute("INSERT INTO assistance (name, table_iv_case, created) VALUES (?, ?, ?)",
                          (assistance.name, assistance.table_iv_case, _now()))
        con.executemany("INSERT INTO assistance_gains (assistance_id, joint_index, joint, damping, stiffness) "
                        "VALUES (?, ?, ?, ?, ?)",
                        [(cur.lastrowid, j, JOINTS[j], float(assistance.damping[j]), float(assistance.stiffness[j]))
                         for j in range(N_JOINTS)])
        return cur.lastrowid

    def assistance(self, assistance_id: int) -> Assistance:
        name, case = self._one("SELECT name, table_iv_case FROM assistance WHERE id = ?", assistance_id,
                               "assistance setting")
        rows = self.connection.execute("SELECT damping, stiffness FROM assistance_gains WHERE assistance_id = ? "
                                       "ORDER BY joint_index", (assistance_id,)).fetchall()
        gains = np.array(rows, dtype=float).reshape(-1, 2)
        return Assistance(name, gains[:, 0], gains[:, 1], case)

    def find_assistance(self, assistance: Assistance) -> int | None:
        """The id of a stored setting with the same name, case and (bit-equal) gains, if any."""
        for (aid,) in self.connection.execute("SELECT id FROM assistance WHERE name = ? AND table_iv_case IS ? "
                                              "ORDER BY id", (assistance.name, assistance.table_iv_case)).fetchall():
            stored = self.assistance(aid)
            if np.array_equal(stored.damping, assistance.damping) and np.array_equal(stored.stiffness,
                                                                                     assistance.stiffness):
                return aid
        return None

    # -- sessions -------------------------------------------------------------------------------------
    def add_session(self, session: Session) -> int:
        """One transaction: the session row, then its measures, each checked as it is written (a NaN
        measure refuses the whole record)."""
        return self.store_session(session)

    def store_session(self, session: Session, movement: Movement | None = None,
                      assistance: Assistance | None = None) -> int:
        """The session in one transaction with, where given, its movement and assistance: each reused
        where a bit-equal one is stored (found under the write lock), else inserted and its id set in
        the session. Returns the session's id (``session(id)`` has the ids it was stored with)."""
        try:
            with self._write() as con:
                ids = {}
                if movement is not None:
                    ids["movement_id"] = self.find_movement(movement) or self._insert_movement(con, movement)
                if assistance is not None:
                    ids["assistance_id"] = self.find_assistance(assistance) or self._insert_assistance(con, assistance)
                return self._add_session(con, dataclasses.replace(session, **ids))
        except sqlite3.IntegrityError as exc:   # a value only the schema's CHECKs catch
            raise RecordsError(f"session refused by the records schema: {exc}") from None

    def _add_session(self, con, session: Session) -> int:
        m = session.measures
        if len(session.calibration) != 3:
            raise RecordsError(f"calibration needs (L_u1, L_u2, L_l), got {session.calibration!r}")
        self._require("patients", session.patient_id, "patient")
        self._require("movements", session.movement_id, "movement")
        self._require("assistance", session.assistance_id, "assistance setting")
        stop_time = None if m.stop_time is None else _finite("stop_time", m.stop_time)
        cur = con.execute(
            "INSERT INTO sessions (patient_id, movement_id, assistance_id, started, seed, upper_arm, "
            "upper_orthosis, forearm_orthosis, steps, duration, peak_shoulder_flexion, peak_elbow_flexion, "
            "stop_kind, stop_reason, stop_time) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (session.patient_id, session.movement_id, session.assistance_id, session.started,
             sqlite_int("seed", session.seed, 0),
             *(_finite(n, v) for n, v in zip(("L_u1", "L_u2", "L_l"), session.calibration)), int(m.steps),
             _finite("duration", m.duration), _finite("peak_shoulder_flexion", m.peak_shoulder_flexion),
             _finite("peak_elbow_flexion", m.peak_elbow_flexion), m.stop_kind, m.stop_reason, stop_time))
        session_id = cur.lastrowid
        for j, joint in enumerate(JOINTS):
            con.execute("INSERT INTO session_measures (session_id, joint_index, joint, unit, rms_error, "
                        "max_abs_error) VALUES (?, ?, ?, ?, ?, ?)",
                        (session_id, j, joint, ERROR_UNITS[j], _finite(f"rms_error[{joint}]", m.rms_error[j]),
                         _finite(f"max_abs_error[{joint}]", m.max_abs_error[j])))
        return session_id

    def session(self, session_id: int) -> Session:
        row = self._one("SELECT patient_id, movement_id, assistance_id, started, seed, upper_arm, upper_orthosis, "
                        "forearm_orthosis, steps, duration, peak_shoulder_flexion, peak_elbow_flexion, stop_kind, "
                        "stop_reason, stop_time FROM sessions WHERE id = ?", session_id, "session")
        errors = self.connection.execute("SELECT rms_error, max_abs_error FROM session_measures WHERE session_id = ? "
                                         "ORDER BY joint_index", (session_id,)).fetchall()
        errors = np.array(errors, dtype=float).reshape(-1, 2)
        measures = Measures(errors[:, 0], errors[:, 1], *row[8:])
        return Session(row[0], row[1], row[2], row[4], tuple(row[5:8]), measures, row[3])

    # -- listing (plain rows for the CLI) -------------------------------------------------------------
    def list_rows(self, kind: str) -> tuple[tuple[str, ...], list[tuple]]:
        """(header, rows) of a table's summary: patients, movements, assistance or sessions."""
        queries = {
            "patients": (("id", "name", "arm", "notes", "created"),
                         "SELECT id, name, arm, notes, created FROM patients ORDER BY id"),
            "movements": (("id", "name", "rate_hz", "samples", "duration_s", "patient", "source"),
                          "SELECT m.id, m.name, m.rate, m.n_samples, (m.n_samples - 1) / m.rate, "
                          "coalesce(p.name, '-'), m.source FROM movements m "
                          "LEFT JOIN patients p ON p.id = m.patient_id ORDER BY m.id"),
            "assistance": (("id", "name", "table_iv_case"),
                           "SELECT id, name, coalesce(table_iv_case, '-') FROM assistance ORDER BY id"),
            "sessions": (("id", "started", "patient", "movement", "assistance", "seed", "duration_s", "stop",
                          "rms_theta4_deg", "rms_theta6_deg"),
                         "SELECT s.id, s.started, p.name, m.name, a.name, s.seed, s.duration, "
                         "coalesce(s.stop_kind, '-'), t4.rms_error, t6.rms_error FROM sessions s "
                         "JOIN patients p ON p.id = s.patient_id JOIN movements m ON m.id = s.movement_id "
                         "JOIN assistance a ON a.id = s.assistance_id "
                         "JOIN session_measures t4 ON t4.session_id = s.id AND t4.joint = 'theta4' "
                         "JOIN session_measures t6 ON t6.session_id = s.id AND t6.joint = 'theta6' ORDER BY s.id"),
        }
        if kind not in queries:
            raise RecordsError(f"records list: {kind!r} is not one of {sorted(queries)}")
        header, sql = queries[kind]
        return header, self.connection.execute(sql).fetchall()

    # -- helpers --------------------------------------------------------------------------------------
    def _one(self, sql: str, row_id: int, what: str) -> tuple:
        row = self.connection.execute(sql, (sqlite_int(f"{what} id", row_id, 1),)).fetchone()
        if row is None:
            raise RecordsError(f"no {what} with id {row_id} in {self.path}")
        return row

    def _require(self, table: str, row_id: int, what: str) -> None:
        # Foreign keys would refuse the row too, but SQLite's message does not say which id is missing.
        if self.connection.execute(f"SELECT 1 FROM {table} WHERE id = ?",
                                   (sqlite_int(f"{what} id", row_id, 1),)).fetchone() is None:
            raise RecordsError(f"no {what} with id {row_id} in {self.path}")


# ------------------------------------------------------------------------------------------------ running
def run_measures(patient: Patient, movement: Movement, assistance: Assistance, seed: int,
                 config=None) -> tuple[Measures, tuple[float, float, float]]:
    """Run the movement with the assistance on the patient's arm (episode.run_fixed, the rollout of the
    Table IV report): (its measures, the arm's calibration L_u1, L_u2, L_l)."""
    from .env import IpamEnv
    from .episode import assistance_action, run_fixed

    try:
        env = IpamEnv(subject=patient.arm, movement=movement, config=config)
        action = assistance_action(env, assistance.damping, assistance.stiffness)
    except ValueError as exc:   # an unknown arm (ConfigError), gains outside the action's ranges
        raise RecordsError(f"cannot run {movement.name!r} with {assistance.name!r} on arm {patient.arm!r}: "
                           f"{exc}") from None
    try:
        episode = run_fixed(env, action, seed)
    finally:
        env.close()
    arm = env.physics.arm
    return Measures.of(episode), (arm.upper_arm, arm.upper_orthosis, arm.forearm_orthosis)


def record_session(store: RecordStore, patient_id: int, movement_id: int, assistance_id: int, seed: int = 0,
                   config=None) -> int:
    """Run a session from stored records and store it with its measures; returns its id."""
    measures, calibration = run_measures(store.patient(patient_id), store.movement(movement_id),
                                         store.assistance(assistance_id), sqlite_int("seed", seed, 0), config)
    return store.add_session(Session(patient_id, movement_id, assistance_id, seed, calibration, measures))


def run_session(store: RecordStore, patient_id: int, movement: Movement, assistance: Assistance, seed: int = 0,
                config=None) -> int:
    """Run a movement with an assistance on a stored patient, then store movement, assistance (each
    reused where stored bit-equal) and session in one transaction: a run that fails stores nothing."""
    measures, calibration = run_measures(store.patient(patient_id), movement, assistance,
                                         sqlite_int("seed", seed, 0), config)
    return store.store_session(Session(patient_id, 0, 0, seed, calibration, measures), movement, assistance)


def replay_session(store: RecordStore, session_id: int, config=None) -> tuple[Session, Measures,
                                                                              tuple[float, float, float]]:
    """Re-run a stored session (its patient's arm, movement, assistance and seed): (the stored session, the
    new measures, the new calibration). Same code and configs give bit-equal measures."""
    stored = store.session(session_id)
    measures, calibration = run_measures(store.patient(stored.patient_id), store.movement(stored.movement_id),
                                         store.assistance(stored.assistance_id), stored.seed, config)
    return stored, measures, calibration
