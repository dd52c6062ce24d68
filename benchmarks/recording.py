"""``bilateral-bench record``: one episode to a rerun recording (.rrd), the rerun viewer, or an mp4 video.

    bilateral-bench record --protocol active --exercise flexion --subject S5 --policy fuzzy --seed 0 \\
        --out episode.rrd [--spawn] [--video episode.mp4] [--max-steps N]

Heavy modules (gymnasium envs, rerun, imageio) are imported inside the functions, so that the CLI's
parser stays fast to build. A video is encoded as the episode runs, one frame per step (no frames
held in memory), with a progress bar on stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

from bilateral_env.config import UserError

VIDEO_FPS = 10  # the control loop's rate: one frame per step plays the episode in real time


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--protocol", default="active",
                        help="passive, active, self_mimic or self_cooperative (default: active)")
    parser.add_argument("--exercise", default=None,
                        help="flexion or abduction (passive, active), square (self); default: the protocol's first")
    parser.add_argument("--subject", default="S5", help="subject id of configs/subjects.yaml (default: S5)")
    parser.add_argument("--policy", default="fuzzy",
                        help="a baseline (fuzzy, fixed, stiff) or a trained agent's PATH.zip (default: fuzzy)")
    parser.add_argument("--seed", type=int, default=0, help="episode seed (default: 0)")
    parser.add_argument("--out", type=Path, default=None, help="write the rerun recording to this .rrd file")
    parser.add_argument("--spawn", action="store_true", help="open the rerun viewer (needs a display)")
    parser.add_argument("--video", type=Path, default=None,
                        help="write an mp4 of the episode (10 fps, 640 x 480; a progress bar on stderr)")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="end the episode (a time-limit truncation) after N steps (default: the whole exercise)")


def env_id_for(protocol: str, exercise: str | None) -> str:
    """The registered id of a protocol and exercise; the protocol's first exercise when None."""
    from bilateral_env import ENV_IDS

    matches = [env_id for env_id, (p, e) in ENV_IDS.items() if p == protocol and exercise in (None, e)]
    if not matches:
        pairs = sorted(f"{p}/{e}" for p, e in ENV_IDS.values())
        raise ValueError(f"no env for protocol {protocol!r} and exercise {exercise!r}; valid pairs: {pairs}")
    return matches[0]


@contextlib.contextmanager
def video_stream(path: Path, total_frames: int | None) -> Iterator[Callable[[np.ndarray], None]]:
    """Yield ``append(frame)``, which encodes one frame into the mp4 at ``path`` at once: no frame is
    kept, so memory stays flat over any episode length. A progress bar counts the frames on stderr;
    ``path`` appears only when the video is complete (engine.atomic), never half-written."""
    import imageio.v2 as imageio
    from tqdm import tqdm

    from engine.atomic import atomic_path

    with (atomic_path(path) as tmp, tqdm(total=total_frames, unit="frame", desc=f"video {path.name}",
                                          file=sys.stderr) as progress,
          imageio.get_writer(tmp, fps=VIDEO_FPS, codec="libx264", format="FFMPEG") as writer):
        def append(frame: np.ndarray) -> None:
            writer.append_data(frame)
            progress.update()

        yield append


def record_episode(env: Any, policy: Any, args: argparse.Namespace) -> Any:
    """The rollout, with one rgb_array frame streamed to ``args.video`` after the reset and each step."""
    from engine.rollout import rollout

    if args.video is None:
        return rollout(env, policy, args.seed)
    steps = env.unwrapped.n_nominal if args.max_steps is None else min(args.max_steps, env.unwrapped.n_nominal)
    with video_stream(args.video, total_frames=steps + 1) as append:
        return rollout(env, policy, args.seed, on_step=lambda _k, _info: append(env.render()))


def check_outputs(args: argparse.Namespace) -> None:
    """UserError naming the first output that cannot be written (before the episode is rendered)."""
    from engine.atomic import check_output_file

    if args.max_steps is not None and args.max_steps < 1:
        raise UserError(f"--max-steps must be at least 1, got {args.max_steps}")
    if args.out is None and not args.spawn and args.video is None:
        raise UserError("nothing to write: give --out FILE.rrd, --spawn or --video FILE.mp4")
    for path, flag in ((args.out, "--out"), (args.video, "--video")):
        if path is not None:
            check_output_file(path, flag)
    if args.spawn:
        from bilateral_env.rendering import display_available

        if not display_available():
            raise UserError("--spawn needs a display to open the rerun viewer (no DISPLAY or WAYLAND_DISPLAY); "
                            "write a file with --out FILE.rrd and open it with `rerun FILE.rrd` where a display "
                            "exists")


def main(args: argparse.Namespace) -> int:
    check_outputs(args)
    import gymnasium as gym

    import bilateral_env  # noqa: F401  (registers the env ids)
    from engine.policies import load_policy

    try:
        env_id = env_id_for(args.protocol, args.exercise)
        policy = load_policy(args.policy)
    except (ValueError, ImportError) as exc:
        raise UserError(str(exc)) from exc
    limit = {} if args.max_steps is None else {"max_episode_steps": args.max_steps}
    observation = getattr(policy, "observation", "v1")   # a distilled student may read observation v2
    if observation != "v1":
        limit["observation"] = observation
    with contextlib.ExitStack() as stack:
        env = gym.make(env_id, subject=args.subject, render_mode="rgb_array" if args.video else None, **limit)
        if args.out is not None or args.spawn:
            from bilateral_env.recording import RerunRecorder
            from engine.atomic import atomic_path

            # The .rrd appears at --out only once the recording is closed, whole (never half-written).
            rrd = None if args.out is None else stack.enter_context(atomic_path(args.out))
            env = RerunRecorder(env, path=rrd, spawn=args.spawn)
        try:
            episode = record_episode(env, policy, args)
        finally:
            env.close()   # flushes the recording before atomic_path moves it into place
    written = [str(p) for p in (args.out, args.video) if p is not None]
    print(f"{env_id} {args.subject} {args.policy} seed {args.seed}: {episode.steps} steps, return "
          f"{episode.score:.3f}, safety stop: {episode.safety_stop}; wrote {', '.join(written) or 'nothing'}")
    return 0
