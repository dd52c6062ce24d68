"""``bilateral-bench record``: the .rrd it writes holds the episode it says it ran, step by step."""

from __future__ import annotations

import contextlib
import gc
import io
import weakref

import numpy as np
import pytest
from conftest import read_rrd

from benchmarks import cli
from bilateral_env import layout, metrics, score
from engine.policies import load_policy
from engine.rollout import rollout_by_id

pytest.importorskip("rerun")

ENV_ID = "BilateralActiveAbduction-v0"
STEPS = 12
ARGS = ["record", "--protocol", "active", "--exercise", "abduction", "--subject", "S5", "--policy", "fuzzy",
        "--seed", "0", "--max-steps", str(STEPS)]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The command's .rrd, its printed summary, and the same episode run without a recorder."""
    path = tmp_path_factory.mktemp("record") / "sub" / "episode.rrd"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main([*ARGS, "--out", str(path)]) == 0
    bare = rollout_by_id(ENV_ID, load_policy("fuzzy"), 0, subject="S5", max_episode_steps=STEPS)
    return read_rrd(path), out.getvalue().strip(), bare


def test_summary_names_the_episode_and_its_return(recorded):
    _, summary, bare = recorded
    assert summary.startswith(f"{ENV_ID} S5 fuzzy seed 0: {STEPS} steps, return {bare.score:.3f}, safety stop: None")
    assert summary.endswith("episode.rrd")


def test_rrd_holds_a_pose_per_state_and_a_sample_per_step(recorded):
    rows, _, bare = recorded
    bodies = [e for e in rows if e.startswith("world/bodies/") and "Transform3D:translation" in rows[e]]
    assert {f"world/bodies/{role}_handle" for role in layout.ROLES} <= set(bodies)
    for body in bodies:
        assert len(rows[body]["Transform3D:translation"]) == STEPS + 1, body  # the reset and every step
    for entity in ("errors/master", "reward/total", *(f"reward/{t}" for t in score.TERMS),
                   *(f"gains/K/{arm}" for arm in layout.ROLES)):
        assert len(rows[entity]["Scalars:scalars"]) == STEPS, entity
    events = [text for (text,) in rows["events"]["TextLog:text"]]
    assert events[0] == "episode 1 starts (seed 0)"
    assert events[-1] == f"episode 1 truncated at the exercise's end after {STEPS} steps"
    # The recorded episode is the unrecorded one: the same rewards and master errors, step by step.
    np.testing.assert_array_equal(np.ravel(rows["reward/total"]["Scalars:scalars"]), bare.rewards)
    expected = 1e3 * metrics.error_norms([i["desired"] for i in bare.infos], [i["master"] for i in bare.infos])
    np.testing.assert_allclose(np.ravel(rows["errors/master"]["Scalars:scalars"]), expected, rtol=1e-12)


def test_video_has_a_frame_per_state_and_shows_its_progress(tmp_path, capsys):
    imageio = pytest.importorskip("imageio.v2")
    video = tmp_path / "episode.mp4"
    args = [*ARGS[:-1], "4", "--video", str(video)]
    assert cli.main(args) == 0
    with imageio.get_reader(video, format="FFMPEG") as reader:
        assert reader.count_frames() == 5  # the reset and 4 steps
        assert reader.get_data(0).shape == (480, 640, 3)
    progress = capsys.readouterr().err
    assert "video episode.mp4: 100%" in progress and "5/5" in progress
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episode.mp4"]   # no temporary file left


def test_video_stream_encodes_each_frame_at_once_and_keeps_none(tmp_path):
    """Memory stays flat over an episode: after ``append`` returns, at most the latest frame is held."""
    pytest.importorskip("imageio.v2")
    from benchmarks.recording import video_stream

    alive = []
    with video_stream(tmp_path / "v.mp4", total_frames=6) as append:
        for k in range(6):
            frame = np.full((48, 64, 3), 40 * k, np.uint8)
            alive.append(weakref.ref(frame))
            append(frame)
            del frame
            gc.collect()
            kept = sum(ref() is not None for ref in alive)
            assert kept <= 1, f"{kept} frames kept after {k + 1} appends"   # the encoder's pipe holds the last
    assert (tmp_path / "v.mp4").stat().st_size > 0


def test_an_interrupted_video_leaves_no_file(tmp_path):
    pytest.importorskip("imageio.v2")
    from benchmarks.recording import video_stream

    with pytest.raises(KeyboardInterrupt), video_stream(tmp_path / "v.mp4", total_frames=10) as append:
        append(np.zeros((48, 64, 3), np.uint8))
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("extra", "named"), [
    (["--policy", "fuzy", "--out", "x.rrd"], "unknown policy 'fuzy'"),
    (["--policy", "missing/agent.zip", "--out", "x.rrd"], "not found: missing/agent.zip"),
    (["--protocol", "self_mimic", "--exercise", "flexion", "--out", "x.rrd"], "no env for protocol"),
    (["--max-steps", "0", "--out", "x.rrd"], "--max-steps must be at least 1"),
    ([], "nothing to write"),
])
def test_bad_input_is_refused_with_exit_code_2(extra, named, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["record", *extra]) == 2
    assert named in capsys.readouterr().err
    assert not (tmp_path / "x.rrd").exists()
