"""Rendering for a new user (issue 14): headless by default, a Python error where no window can open,
a quiet exit with an unclosed renderer, and a frame that shows both robots, both arms and the patient."""

import copy
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import mujoco
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
HEADLESS_ERROR = "render_mode='human' needs a display"


def run_headless(script: str, cwd: Path) -> subprocess.CompletedProcess:
    """``script`` in a fresh interpreter with no display and no MUJOCO_GL, as a new user's shell has."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, "-c", textwrap.dedent(script)], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=120)


def assert_quiet(result: subprocess.CompletedProcess, cwd: Path) -> None:
    assert result.returncode == 0, result.stderr
    for noise in ("Traceback", "Exception ignored", "GLFW"):
        assert noise not in result.stderr, result.stderr
    assert not (cwd / "MUJOCO_LOG.TXT").exists()   # MuJoCo writes it on a fatal error in C


def test_headless_rgb_array_works_by_default_and_exits_quietly_unclosed(tmp_path):
    """Items 3 and 4: with neither a display nor MUJOCO_GL, the first rgb_array frame switches MuJoCo to
    OSMesa, and only then (a process that does not render never loads it); the env is left unclosed, and
    the interpreter's exit frees its renderer without a traceback. Gymnasium's check_env with its render
    check gets a Python error for "human", naming the cause."""
    result = run_headless("""
        import os
        import numpy as np, gymnasium as gym, bilateral_env
        from gymnasium.utils.env_checker import check_env
        import sys
        env = gym.make("BilateralActive-v1", render_mode="rgb_array")
        env.reset(seed=0)
        print("osmesa_before_render", "mujoco.osmesa" in sys.modules)
        frame = env.render()
        print("osmesa_after_render", "mujoco.osmesa" in sys.modules)
        print("frame", frame.shape, frame.dtype, len(np.unique(frame.reshape(-1, 3), axis=0)))
        try:
            check_env(gym.make("BilateralActive-v1").unwrapped)
        except RuntimeError as exc:
            print("check_env:", exc)
    """, tmp_path)
    assert_quiet(result, tmp_path)
    lines = dict(line.split(maxsplit=1) for line in result.stdout.splitlines())
    assert (lines["osmesa_before_render"], lines["osmesa_after_render"]) == ("False", "True")
    shape, dtype, colours = lines["frame"].rsplit(maxsplit=2)
    assert (shape, dtype) == ("(480, 640, 3)", "uint8")
    assert int(colours) > 1000   # a shaded scene, not a blank frame
    assert lines["check_env:"].startswith(HEADLESS_ERROR)


def test_without_a_display_rendering_raises_errors_that_name_cause_and_fix(tmp_path):
    """Item 2; and item 3 where MuJoCo was imported first (it chose GLFW: the frame still comes, through
    OSMesa) and where PyOpenGL was already set up for another platform (OSMesa cannot load: the fix)."""
    result = run_headless("""
        import os
        import mujoco
        import gymnasium as gym, bilateral_env
        for mode in ("human", "rgb_array"):
            try:
                env = gym.make("BilateralActive-v1", render_mode=mode)
                env.reset(seed=0)
                print(mode, env.render().shape)
            except RuntimeError as exc:
                print(mode, exc)
    """, tmp_path)
    assert_quiet(result, tmp_path)
    human, rgb_array = result.stdout.splitlines()
    assert human.startswith(f"human {HEADLESS_ERROR} to open MuJoCo's viewer window; none found (DISPLAY and "
                            "WAYLAND_DISPLAY are unset). Use render_mode='rgb_array'")
    assert rgb_array == "rgb_array (480, 640, 3)"
    result = run_headless("""
        import os
        os.environ["PYOPENGL_PLATFORM"] = "glx"
        import OpenGL
        import gymnasium as gym, bilateral_env
        env = gym.make("BilateralActive-v1", render_mode="rgb_array")
        env.reset(seed=0)
        try:
            env.render()
        except RuntimeError as exc:
            print(exc)
    """, tmp_path)
    assert_quiet(result, tmp_path)
    assert result.stdout.startswith("render_mode='rgb_array' found no OpenGL backend")
    assert "PyOpenGL was already imported for platform 'glx'" in result.stdout
    assert "Set MUJOCO_GL=osmesa" in result.stdout


def geoms_of(model: mujoco.MjModel, part: str) -> list[int]:
    """The geoms of one part of the scene: a robot (links, sensor, handle), a patient arm, or the
    patient's torso and head (world geoms behind the shoulders' plane)."""
    if part == "patient":
        return [g for g in range(model.ngeom) if model.geom_bodyid[g] == 0 and model.geom_pos[g][0] < 0
                and model.geom_pos[g][2] > -0.5]
    role, kind = part.split()
    names = [model.body(model.geom_bodyid[g]).name for g in range(model.ngeom)]
    arm = f"{role}_arm_"
    if kind == "arm":
        return [g for g, name in enumerate(names) if name.startswith(arm)]
    return [g for g, name in enumerate(names) if name.startswith(f"{role}_") and not name.startswith(arm)]


def scene_extent(frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the pixels that are not the black background."""
    return np.nonzero(frame.max(axis=-1) > 8)


@pytest.mark.parametrize(("env_id", "highest_step"), [("BilateralActive-v0", 130), ("BilateralSelfMimic-v0", 200)])
def test_the_frame_is_centred_and_shows_both_robots_both_arms_and_the_patient(env_id, highest_step, make_env):
    """Item 8's camera: each part, made invisible, changes the frame (it was in view, not hidden behind
    another); the scene fills the frame, centred; with the hands at their highest (the flexion's top
    at 13 s, the square's upper side at 20 s), nothing leaves the frame."""
    env = make_env(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    model, data = env.unwrapped.model, env.unwrapped.data
    camera = env.unwrapped._renderer.camera
    for part in ("master robot", "slave robot", "master arm", "slave arm", "patient"):
        hidden = copy.deepcopy(model)
        hidden.geom_rgba[geoms_of(model, part), 3] = 0.0
        with mujoco.Renderer(hidden, *frame.shape[:2]) as renderer:
            renderer.update_scene(data, camera=camera)
            changed = np.any(renderer.render() != frame, axis=-1).mean()
        assert 0.004 < changed < 0.5, f"{part}: {changed:.2%} of the frame"
    rows, cols = scene_extent(frame)
    height, width = frame.shape[:2]
    assert max((rows.max() - rows.min()) / height, (cols.max() - cols.min()) / width) > 0.7   # fills the frame
    assert abs((rows.min() + rows.max()) / 2 - height / 2) < 0.1 * height
    assert abs((cols.min() + cols.max()) / 2 - width / 2) < 0.1 * width
    for _ in range(highest_step):
        env.step(np.zeros(env.action_space.shape, np.float32))
    for extent, size in zip(scene_extent(env.render()), (height, width)):
        assert extent.min() > 0 and extent.max() < size - 1, "the scene is cut off at the frame's edge"
