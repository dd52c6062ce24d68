"""``bilateral-bench records --db FILE ...``: paper 004's patient records (bilateral_env/ipam/records.py).

- ``add-patient --name NAME --arm KEY [--notes TEXT]``: a patient (creates the file if there is none);
  KEY is the arm: a subjects.yaml id or ipam.yaml's percentile arm (P05F, P95M).
- ``add-session --patient NAME | --patient-id ID --case N [--movement-file YAML] [--seed S]``: run 004
  Table IV's case N on the patient's arm with the committed hand-to-mouth recording (or a Movement
  YAML), then store the movement and assistance (reusing bit-equal stored ones) and the session with
  its measures, in one transaction (a run that fails stores nothing).
- ``list [patients|movements|assistance|sessions]``, ``show SESSION_ID``: plain tables.
- ``replay SESSION_ID [--out DIR]``: re-run the stored movement with the stored assistance and seed on
  the stored patient's arm; prints the new measures beside the stored ones (and whether they are
  bit-equal); ``--out`` writes them to DIR/replay.json (atomically).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from engine.atomic import atomic_write_bytes, check_output_dir, check_output_file

ACTIONS = ("add-patient", "add-session", "list", "show", "replay")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--db", type=Path, required=True, help="the records database (SQLite file)")
    sub = parser.add_subparsers(dest="action", required=True)
    p = sub.add_parser("add-patient", help="add a patient (creates the database if missing)")
    p.add_argument("--name", required=True, help="the patient's (pseudonymous) name, unique")
    p.add_argument("--arm", required=True, help="arm: subjects.yaml id or P05F/P95M (ipam.yaml)")
    p.add_argument("--notes", default="", help="free text about the patient (one line, printed by list)")
    p = sub.add_parser("add-session", help="run a Table IV case on a patient and store the session")
    who = p.add_mutually_exclusive_group(required=True)
    who.add_argument("--patient", help="the patient's name (a name of digits is a name too)")
    who.add_argument("--patient-id", type=int, help="the patient's id (list patients shows it)")
    p.add_argument("--case", type=int, required=True, choices=(1, 2, 3), help="004 Table IV test case")
    p.add_argument("--movement-file", type=Path, default=None,
                   help="a Movement YAML (default: the committed hand-to-mouth recording)")
    p.add_argument("--seed", type=int, default=0, help="the episode's seed, 0 to 2^63 - 1 (default 0)")
    p = sub.add_parser("list", help="list patients, movements, assistance settings or sessions")
    p.add_argument("kind", nargs="?", default="sessions", choices=("patients", "movements", "assistance", "sessions"))
    p = sub.add_parser("show", help="a session: patient, movement, assistance per joint, measures per joint")
    p.add_argument("session_id", type=int)
    p = sub.add_parser("replay", help="re-run a stored session and print its new measures beside the stored")
    p.add_argument("session_id", type=int)
    p.add_argument("--out", type=Path, default=None, help="write DIR/replay.json (replaced atomically)")


def table(header, rows) -> str:
    """Plain, left-aligned columns; floats as %.4f, None as "-"."""
    cells = [[_cell(v) for v in row] for row in rows]
    widths = [max(len(str(h)), *(len(r[i]) for r in cells)) if cells else len(str(h)) for i, h in enumerate(header)]
    lines = ["  ".join(str(h).ljust(w) for h, w in zip(header, widths)).rstrip()]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in cells]
    return "\n".join(lines)


def _cell(v) -> str:
    if isinstance(v, float | np.floating):
        return f"{v:.4f}"
    return "-" if v is None else str(v)


def main(args: argparse.Namespace) -> int:
    from bilateral_env.ipam import records

    create = args.action == "add-patient"
    if create:
        check_output_file(args.db, "--db")
        records.Patient(args.name, args.arm, args.notes)   # a bad name is refused before the file is made
    if getattr(args, "out", None) is not None:   # refused before the replay runs
        check_output_dir(args.out, "--out")
    with records.RecordStore(args.db, create=create) as store:
        return {"add-patient": _add_patient, "add-session": _add_session, "list": _list, "show": _show,
                "replay": _replay}[args.action](store, args)


def _add_patient(store, args) -> int:
    from bilateral_env.config import ConfigError
    from bilateral_env.ipam.env import percentile_or_subject_arm
    from bilateral_env.ipam.physics import default_config
    from bilateral_env.ipam.records import Patient

    cfg = default_config()
    try:
        percentile_or_subject_arm(cfg, args.arm)
    except ConfigError as exc:
        raise ConfigError(f"--arm: {exc}, or ipam.yaml's percentile arms {sorted(cfg.percentile_arms)}") from None
    patient_id = store.add_patient(Patient(args.name, args.arm, args.notes))
    print(f"patient {patient_id}: {args.name} (arm {args.arm}) in {args.db}")
    return 0


def _add_session(store, args) -> int:
    from bilateral_env.ipam.movement import Movement
    from bilateral_env.ipam.physics import default_config
    from bilateral_env.ipam.records import Assistance, run_session, sqlite_int

    if args.patient_id is not None:
        patient_id = sqlite_int("--patient-id", args.patient_id, 1)
        store.patient(patient_id)   # refuses an unknown id before the run
    else:
        patient_id = store.patient_id(args.patient)
    seed = sqlite_int("--seed", args.seed, 0)
    movement = Movement.load(args.movement_file)
    assistance = Assistance.table_iv(default_config(), args.case)
    print(f"running {movement.name} ({movement.duration:g} s) with {assistance.name} for patient {patient_id} ...",
          flush=True)
    session_id = run_session(store, patient_id, movement, assistance, seed)
    s = store.session(session_id)
    print(f"session {session_id}: patient {patient_id}, movement {s.movement_id} ({movement.name}), "
          f"assistance {s.assistance_id} ({assistance.name}), seed {seed}")
    print(_measures_table(s.measures))
    return 0


def _list(store, args) -> int:
    header, rows = store.list_rows(args.kind)
    print(table(header, rows) if rows else f"no {args.kind} in {args.db}")
    return 0


def _show(store, args) -> int:
    from bilateral_env.ipam.arm_model import JOINTS, PRISMATIC

    s = store.session(args.session_id)
    patient, movement, assistance = (store.patient(s.patient_id), store.movement(s.movement_id),
                                     store.assistance(s.assistance_id))
    m = s.measures
    print(f"session {args.session_id}  started {s.started}  seed {s.seed}")
    print(f"patient {s.patient_id}: {patient.name}, arm {patient.arm}; calibration L_u1 {s.calibration[0]:.4f} m, "
          f"L_u2 {s.calibration[1]:.4f} m, L_l {s.calibration[2]:.4f} m")
    print(f"movement {s.movement_id}: {movement.name}, {len(movement.q)} samples at {movement.rate:g} Hz "
          f"({movement.duration:g} s); {movement.source}")
    print(f"assistance {s.assistance_id}: {assistance.name}")
    print(table(("joint", "damping", "stiffness", "units"),
                [(j, c, k, "N s/m, N/m" if p else "N m s/rad, N m/rad")
                 for j, c, k, p in zip(JOINTS, assistance.damping, assistance.stiffness, PRISMATIC)]))
    stop = "none" if m.stop_kind is None else f"{m.stop_kind} at {m.stop_time:.3f} s ({m.stop_reason})"
    print(f"ran {m.duration:.3f} s in {m.steps} steps; safety stop: {stop}; peak shoulder flexion "
          f"{m.peak_shoulder_flexion:.2f} deg, peak elbow flexion {m.peak_elbow_flexion:.2f} deg")
    print(_measures_table(m))
    return 0


def _measures_table(m) -> str:
    from bilateral_env.ipam.arm_model import JOINTS
    from bilateral_env.ipam.episode import ERROR_UNITS

    return table(("joint", "unit", "rms_error", "max_abs_error"),
                 list(zip(JOINTS, ERROR_UNITS, m.rms_error.tolist(), m.max_abs_error.tolist())))


def _replay(store, args) -> int:
    from bilateral_env.ipam.arm_model import JOINTS
    from bilateral_env.ipam.episode import ERROR_UNITS
    from bilateral_env.ipam.records import replay_session

    stored, new, calibration = replay_session(store, args.session_id)
    old = stored.measures
    print(f"replay of session {args.session_id} (seed {stored.seed})")
    print(table(("joint", "unit", "stored_rms", "replay_rms", "stored_max_abs", "replay_max_abs"),
                list(zip(JOINTS, ERROR_UNITS, old.rms_error.tolist(), new.rms_error.tolist(),
                         old.max_abs_error.tolist(), new.max_abs_error.tolist()))))
    print(table(("measure", "stored", "replay"),
                [("duration_s", old.duration, new.duration), ("steps", old.steps, new.steps),
                 ("peak_shoulder_flexion_deg", old.peak_shoulder_flexion, new.peak_shoulder_flexion),
                 ("peak_elbow_flexion_deg", old.peak_elbow_flexion, new.peak_elbow_flexion),
                 ("stop", old.stop_kind, new.stop_kind)]))
    same = new.same_as(old)
    diff = float(np.abs(new.rms_error - old.rms_error).max())
    print("replay measures: bit-equal to the stored ones" if same else
          f"replay measures: DIFFER from the stored ones (max |rms difference| {diff:.3g})")
    if tuple(calibration) != tuple(stored.calibration):
        print(f"note: the arm's calibration is now {calibration}, stored {stored.calibration} (arm config changed)")
    if args.out is not None:
        atomic_write_bytes(Path(args.out) / "replay.json", json.dumps({
            "db": str(args.db), "session_id": args.session_id, "seed": stored.seed, "bit_equal": same,
            "joints": list(JOINTS), "units": list(ERROR_UNITS),
            "stored": _plain(old, stored.calibration), "replay": _plain(new, calibration)}, indent=2).encode())
        print(f"wrote {args.out}/replay.json")
    return 0


def _plain(m, calibration) -> dict:
    return {"rms_error": m.rms_error.tolist(), "max_abs_error": m.max_abs_error.tolist(), "steps": m.steps,
            "duration": m.duration, "peak_shoulder_flexion": m.peak_shoulder_flexion,
            "peak_elbow_flexion": m.peak_elbow_flexion, "stop_kind": m.stop_kind, "stop_reason": m.stop_reason,
            "stop_time": m.stop_time, "calibration": list(calibration)}
