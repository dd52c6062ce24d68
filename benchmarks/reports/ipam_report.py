"""``bilateral-bench ipam-report --out DIR``: paper 004's three Table IV cases on the hand-to-mouth movement.

Runs IpamHandToMouth-v1 (P50M) with each case's fixed gains (Table IV), and writes atomically:
``report.md`` (joint RMS tracking errors per case, peaks, steps/s), ``cyclograms.png`` (shoulder
flexion vs elbow flexion, 004 Fig. 6) and ``results.json``. Errors: true arm coordinates (MuJoCo)
minus the prescribed movement, per 500 Hz tick, RMS over the movement, mm (d1, d2) and deg.
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import numpy as np

from engine.atomic import atomic_write_bytes, check_output_dir

JOINT_LABELS = ("d1 (mm)", "d2 (mm)", "theta3 abd (deg)", "theta4 sh. flex (deg)", "theta5 rot (deg)",
                "theta6 elbow (deg)")
FIG6_SHAPE = ("004 Fig. 6 (text, V): case 2's cyclogram is shifted left and compressed horizontally (less "
              "shoulder flexion), elbow unaffected; case 3's is shifted down and compressed, less than case 2 "
              "(lower elbow torques), shoulder unaffected; the coordination pattern is preserved.")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="output folder (each file written atomically)")
    parser.add_argument("--env-id", default="IpamHandToMouth-v1",
                        help="an iPAM env id (bilateral_env.IPAM_IDS: the P50M, P05F and P95M arms)")
    parser.add_argument("--movement-file", type=Path, default=None,
                        help="a Movement YAML to run instead of the committed hand-to-mouth recording")


def run_case(env_id: str, case: int | str, movement=None) -> dict:
    """A Table IV case (1, 2, 3: its fixed gains) or "fuzzy" (controllers/joint_fuzzy.py) on the movement."""
    import gymnasium as gym

    from bilateral_env.ipam.env import table_iv_action
    from bilateral_env.ipam.episode import run_policy, tracking_errors
    from controllers.joint_fuzzy import JointFuzzyScheduler

    env = gym.make(env_id, movement=movement).unwrapped   # None: the committed recording
    if case == "fuzzy":
        scheduler = JointFuzzyScheduler(env.cfg)
        episode = run_policy(env, lambda obs: scheduler.predict(obs)[0], seed=0)
    else:
        action = table_iv_action(env.cfg, case)
        episode = run_policy(env, lambda obs: action, seed=0)
    env.close()
    rms, max_abs = tracking_errors(episode.q_true, episode.q_prescribed)
    return {"case": case, "steps": episode.steps, "steps_per_s": episode.steps / episode.elapsed,
            "stop": episode.stop, "rms": rms.tolist(), "max_abs": max_abs.tolist(), "q_true": episode.q_true,
            "q_prescribed": episode.q_prescribed}


def cyclogram_png(results: list[dict]) -> bytes:
    from matplotlib.figure import Figure

    from bilateral_env.ipam.arm_model import clinical_degrees

    fig = Figure(figsize=(5.5, 5), layout="constrained")
    ax = fig.subplots()
    sh, el = clinical_degrees(results[0]["q_prescribed"])
    ax.plot(sh, el, "k:", label="prescribed (recording)")
    for res, style in zip(results, ("C0-", "C1-", "C2-", "C3--")):
        sh, el = clinical_degrees(res["q_true"])
        ax.plot(sh, el, style, label=f"case {res['case']}" if res["case"] != "fuzzy" else "fuzzy (joint space)")
        ax.plot(sh[0], el[0], "kD", ms=5)
    ax.set_xlabel("shoulder flexion theta4 (deg)")
    ax.set_ylabel("elbow flexion (deg, theta6 + 90)")
    ax.set_title("Cyclograms of 004 Table IV's cases (cf. 004 Fig. 6); D = start")
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def markdown(results: list[dict], env_id: str, movement) -> str:
    from bilateral_env.ipam.arm_model import clinical_degrees

    lines = [f"# Paper 004's Table IV cases on the hand-to-mouth movement ({env_id})", "",
             "Command: `bilateral-bench ipam-report --out DIR`. Errors: MuJoCo's arm coordinates minus the "
             f"prescribed (recorded) movement at every 500 Hz tick, RMS (max abs) over the {movement.duration:g} s "
             f"movement ({movement.name}: {movement.source}).", "",
             "| case | " + " | ".join(JOINT_LABELS) + " |", "|---" * 7 + "|"]
    for r in results:
        cells = [f"{a:.2f} ({b:.1f})" for a, b in zip(r["rms"], r["max_abs"])]
        lines.append(f"| {r['case']} | " + " | ".join(cells) + " |")
    lines += ["", "| case | peak shoulder flexion (deg) | peak elbow flexion (deg) | stop | env steps/s |",
              "|---|---|---|---|---|"]
    sh, el = clinical_degrees(results[0]["q_prescribed"])
    lines.append(f"| prescribed | {sh.max():.1f} | {el.max():.1f} | - | - |")
    for r in results:
        sh, el = clinical_degrees(r["q_true"])
        lines.append(f"| {r['case']} | {sh.max():.1f} | {el.max():.1f} | {r['stop']} | {r['steps_per_s']:.0f} |")
    peaks = [clinical_degrees(r["q_true"]) for r in results[:3]]
    (s1, e1), (s2, e2), (s3, e3) = ((a.max(), b.max()) for a, b in peaks)
    lines += ["", "![cyclograms](cyclograms.png)", "", FIG6_SHAPE, "",
              f"Measured here: case 2 lowers the peak shoulder flexion by {s1 - s2:.1f} deg and changes the "
              f"elbow's by {e2 - e1:+.1f} deg; case 3 changes the peak elbow flexion by {e3 - e1:+.1f} deg and "
              f"the shoulder's by {s3 - s1:+.1f} deg.", "",
              "Row *fuzzy*: paper 000's fuzzy adaptive admittance adapted to the joint space "
              "(controllers/joint_fuzzy.py: Table 1 on each rotation's joint force and its rate moves the "
              "stiffness between Table IV's low and high assistance; d1, d2 and the damping at Table IV's "
              "values). On this passive arm it yields to the arm's own resistance, so it tracks between "
              "cases 1 and 2.", ""]
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    import bilateral_env
    from bilateral_env.config import UserError
    from bilateral_env.ipam.movement import Movement

    if args.env_id not in bilateral_env.IPAM_IDS:
        raise UserError(f"--env-id {args.env_id!r} is not an iPAM env id; one of {sorted(bilateral_env.IPAM_IDS)}")
    check_output_dir(args.out, "--out")
    movement = Movement.load(args.movement_file)
    results = []
    for case in (1, 2, 3, "fuzzy"):
        print(f"{args.env_id}: {'Table IV case ' + str(case) if case != 'fuzzy' else 'the fuzzy scheduler'} on "
              f"{movement.name} ...", flush=True)
        results.append(run_case(args.env_id, case, movement))
    # Every file made first, then each written atomically into --out, beside whatever else the folder
    # holds (the folder is never replaced): a failure while making them leaves the old report whole.
    plain = [{k: v for k, v in r.items() if not isinstance(v, np.ndarray)} for r in results]
    files = {"results.json": json.dumps({"env_id": args.env_id, "movement": movement.name, "joints": JOINT_LABELS,
                                         "cases": plain}, indent=2).encode(),
             "cyclograms.png": cyclogram_png(results),
             "report.md": markdown(results, args.env_id, movement).encode()}
    for name, data in files.items():
        atomic_write_bytes(Path(args.out) / name, data)
    print(f"wrote {args.out}/report.md, cyclograms.png, results.json")
    return 0
