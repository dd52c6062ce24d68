"""Record an episode to rerun: the 3-D scene, the handle paths, the forces and the scheduler's signals.

``RerunRecorder`` wraps any of the package's envs (``gym.make(...)`` or the bare env). It only reads
the simulator and the step's ``info``; it never writes to ``MjData``, so a recorded episode is the
same episode as an unrecorded one (tests/test_recording.py holds that to bit equality).

Entity layout (timelines ``sim_time``, seconds from ``info["time"]``, and ``step``, a count that
keeps rising across resets so that several episodes in one recording stay apart):

- ``world/bodies/<body>``: each MuJoCo body's world pose (per step); its geoms below it, static.
- ``world/paths/<name>``: reference, desired (master and slave), measured master and slave, and the
  patient's intended paths (master and slave), world frame, accumulated.
- ``world/forces/<arm>``: the patient's force on each handle, an arrow at the handle (world frame).
- ``errors/<name>``: master error, master-slave error, trajectory deviation, intention error, mm.
- ``gains/B/<arm>``, ``gains/K/<arm>``: damping and stiffness per axis (x, y, z).
- ``fuzzy_U/dB/<arm>``, ``fuzzy_U/dK/<arm>``: the action, the normalised fuzzy outputs U.
- ``reward/<term>`` for score.TERMS and ``reward/total``; ``safety/stopped`` (0 or 1).
- ``events``: text log of episode starts and ends and of safety stops.

Cost: per step the wrapper only copies arrays into buffers; every ``flush_every`` steps it sends them
to rerun as columns (one ``send_columns`` per entity) and logs the paths as they stand then.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from . import layout, metrics
from .rendering import display_available
from .score import TERMS

TIMELINE = "sim_time"
STEP_TIMELINE = "step"
PATH_RADIUS = 0.003  # m
FORCE_ARROW_SCALE = 0.005  # m of arrow per N: a 20 N push draws a 10 cm arrow
PATH_NAMES = ("reference", "desired_master", "desired_slave", "master", "slave", "intended_master",
              "intended_slave")
PATH_COLORS = {"reference": (150, 150, 150), "desired_master": (40, 120, 255), "desired_slave": (40, 200, 255),
               "master": (230, 60, 40), "slave": (255, 160, 0), "intended_master": (60, 200, 80),
               "intended_slave": (150, 230, 60)}
ERROR_NAMES = ("master", "master_slave", "deviation", "intention")
AXIS_NAMES = list(layout.AXES)


def _rgba8(rgba: np.ndarray) -> np.ndarray:
    return np.clip(np.round(np.asarray(rgba) * 255), 0, 255).astype(np.uint8)


def _xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) quaternions as rerun's (x, y, z, w)."""
    return np.roll(np.asarray(quat_wxyz, dtype=np.float32), -1, axis=-1)


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals, so that rerun shades the STL meshes smoothly."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    face_normals = np.cross(b - a, c - a)
    normals = np.zeros_like(vertices)
    for i in range(3):
        np.add.at(normals, faces[:, i], face_normals)
    norm = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals / np.where(norm > 0, norm, 1.0)


def _strip_batch(strips: list[np.ndarray]) -> Any:
    """Many line strips as one Arrow list array: rerun's own conversion loops over the strips in Python."""
    import pyarrow as pa
    import rerun as rr
    from rerun.encodings import Vec3DBatch

    offsets = np.concatenate([[0], np.cumsum([len(strip) for strip in strips])]).astype(np.int32)
    points = Vec3DBatch(np.concatenate(strips).astype(np.float32)).as_arrow_array()
    return pa.ListArray.from_arrays(offsets, points, type=rr.components.LineStrip3DBatch._ARROW_DATATYPE)


def geom_archetype(model: mujoco.MjModel, geom: int) -> Any | None:
    """The rerun archetype of one MuJoCo geom in its own frame; None for types not drawn."""
    import rerun as rr

    gtype, size = model.geom_type[geom], model.geom_size[geom]
    color = _rgba8(model.geom_rgba[geom])
    if gtype == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        v0, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        f0, nf = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        vertices, faces = model.mesh_vert[v0:v0 + nv], model.mesh_face[f0:f0 + nf]
        return rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces,
                         vertex_normals=_vertex_normals(vertices, faces), albedo_factor=color)
    if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
        # MuJoCo's capsule is centred on the geom origin; rerun's runs from the origin along +z.
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]],
                             colors=[color], fill_mode="solid")
    if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color], fill_mode="solid")
    if gtype == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode="solid")
    if gtype in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_ELLIPSOID):
        radii = [size[0]] * 3 if gtype == mujoco.mjtGeom.mjGEOM_SPHERE else size
        return rr.Ellipsoids3D(half_sizes=[radii], colors=[color], fill_mode="solid")
    return None


def body_entity(model: mujoco.MjModel, body: int) -> str:
    return f"world/bodies/{model.body(body).name}" if body > 0 else "world/furniture"


def drawn_bodies(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the moving bodies that carry a geom (world, id 0, is static)."""
    return np.array(sorted({int(b) for b in model.geom_bodyid if b > 0}))


def scene_blueprint() -> Any:
    """3-D view beside the error plots, gain plots, fuzzy outputs, rewards and the event log."""
    import rerun.blueprint as rrb

    # The paths are logged as they stand every few steps; the latest one is the whole path so far.
    scene = rrb.Spatial3DView(origin="world", name="Scene")
    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin="errors", name="Errors (mm)"),
        rrb.TimeSeriesView(origin="gains/B", name="Damping B (N s/m)"),
        rrb.TimeSeriesView(origin="gains/K", name="Stiffness K (N/m)"),
    )
    more = rrb.Vertical(
        rrb.TimeSeriesView(origin="fuzzy_U", name="Fuzzy outputs U"),
        rrb.TimeSeriesView(origin="reward", name="Reward terms"),
        rrb.TimeSeriesView(origin="safety", name="Safety stop"),
        rrb.TextLogView(origin="events", name="Events"),
    )
    return rrb.Blueprint(rrb.Horizontal(scene, plots, more, column_shares=[3, 2, 2]), collapse_panels=True)


class _StepBuffer:
    """What one flush sends: per-step rows since the last flush, as lists of arrays."""

    def __init__(self) -> None:
        self.rows: dict[str, list[np.ndarray]] = {}

    def add(self, **values: Any) -> None:
        for key, value in values.items():
            self.rows.setdefault(key, []).append(np.array(value, dtype=np.float64))

    def stacked(self, key: str) -> np.ndarray:
        return np.stack(self.rows[key])

    def __len__(self) -> int:
        return len(self.rows.get("time", ()))

    def clear(self) -> None:
        self.rows.clear()


class RerunRecorder(gym.Wrapper):
    """Log each step of a bilateral env to a rerun recording (module docstring: entities and cost).

    ## Arguments
    - ``env``: one of the package's envs, bare or wrapped by ``gym.make``.
    - ``path``: write the recording to this .rrd file.
    - ``spawn``: open a rerun viewer and stream to it (needs a display; RuntimeError otherwise).
      With neither ``path`` nor ``spawn`` the recording stays in memory (``recorder.memory``).
    - ``application_id``: rerun's application id.
    - ``flush_every``: steps buffered between sends to rerun, also the period of the path updates
      (250: 25 s of simulation, under half a second of wall time; each send has a fixed cost per
      entity, so a live viewer's refresh is traded against the overhead benchmarks/perf/recording.py
      measures).
    """

    def __init__(self, env: gym.Env, path: str | Path | None = None, spawn: bool = False,
                 application_id: str = "bilateral-rehab", flush_every: int = 250):
        super().__init__(env)
        import rerun as rr

        if flush_every < 1:
            raise ValueError(f"flush_every must be a positive number of steps, got {flush_every}")
        if spawn and not display_available():
            raise RuntimeError("spawn=True needs a display to open the rerun viewer (no DISPLAY or "
                               "WAYLAND_DISPLAY is set); record to a file with path=... and open it "
                               "with `rerun FILE.rrd` on a machine with a display")
        self.flush_every = int(flush_every)
        self.stream = rr.RecordingStream(application_id)
        self._connect(path, spawn)
        self._bodies = drawn_bodies(self.unwrapped.model)
        self._body_paths = [body_entity(self.unwrapped.model, b) for b in self._bodies]
        self._buffer = _StepBuffer()
        self._path_joins: dict[str, np.ndarray] = {}  # last point sent of each path, to join the next piece
        self._path_pieces = 0
        self._global_step = 0
        self._step_now = 0
        self._episode = 0
        self._episode_steps = 0
        self._log_static_scene()

    # ------------------------------------------------------------------------------ set-up
    def _connect(self, path: str | Path | None, spawn: bool) -> None:
        import rerun as rr

        blueprint = scene_blueprint()
        self.memory = None
        if spawn:
            self.stream.spawn(connect=False)
            sinks = [rr.GrpcSink()] + ([rr.FileSink(str(path))] if path is not None else [])
            self.stream.set_sinks(*sinks, default_blueprint=blueprint)
        elif path is not None:
            self.stream.save(path, default_blueprint=blueprint)
        else:
            self.memory = self.stream.memory_recording()
            self.stream.send_blueprint(blueprint)

    def _log_static_scene(self) -> None:
        """Geometry once: each geom, static, under its body's entity at its pose in the body."""
        import rerun as rr

        model, rec = self.unwrapped.model, self.stream
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for geom in range(model.ngeom):
            shape = geom_archetype(model, geom)
            if shape is None:
                continue
            entity = f"{body_entity(model, model.geom_bodyid[geom])}/geom_{geom}"
            pose = rr.Transform3D(translation=model.geom_pos[geom], quaternion=_xyzw(model.geom_quat[geom]))
            rec.log(entity, pose, shape, static=True)
        for name in PATH_NAMES:
            rec.log(f"world/paths/{name}", rr.LineStrips3D.from_fields(colors=[PATH_COLORS[name]], radii=[PATH_RADIUS]),
                    static=True)
        for arm in layout.ROLES:
            rec.log(f"world/forces/{arm}", rr.Arrows3D.from_fields(colors=[(220, 0, 120)], radii=[0.006]),
                    static=True)
        self._log_series_names()

    def _log_series_names(self) -> None:
        import rerun as rr

        rec = self.stream
        for arm in layout.ROLES:
            for entity in (f"gains/B/{arm}", f"gains/K/{arm}", f"fuzzy_U/dB/{arm}", f"fuzzy_U/dK/{arm}"):
                rec.log(entity, rr.SeriesLines(names=[f"{arm} {a}" for a in AXIS_NAMES]), static=True)
        rec.log("errors/intention", rr.SeriesLines(names=[f"intention {arm}" for arm in layout.ROLES]), static=True)

    # ------------------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._flush()
        obs, info = self.env.reset(seed=seed, options=options)
        self._episode += 1
        self._episode_steps = 0
        self._path_joins = {}  # a new episode's paths start afresh
        self._record_poses(info)
        self._event(info["time"], f"episode {self._episode} starts (seed {seed})", "INFO")
        self._append_path_points(info)
        self._flush()
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._episode_steps += 1
        self._record_step(action, reward, info)
        if info["safety_stop"] is not None:
            self._event(info["time"], f"safety stop: {info['safety_stop']}", "WARN")
        if terminated or truncated:
            self._flush()
            end = "terminated by the watchdog" if terminated else "truncated at the exercise's end"
            self._event(info["time"], f"episode {self._episode} {end} after {self._episode_steps} steps", "INFO")
        elif len(self._buffer) >= self.flush_every:
            self._flush()
        return obs, reward, terminated, truncated, info

    def close(self):
        self._flush()
        self.stream.flush()
        self.stream.disconnect()
        super().close()

    # ------------------------------------------------------------------------------ buffering
    def _record_poses(self, info: dict[str, Any]) -> None:
        data = self.unwrapped.data
        self._step_now = self._global_step
        self._buffer.add(time=info["time"], step=self._step_now, xpos=data.xpos[self._bodies],
                         xquat=data.xquat[self._bodies])
        self._global_step += 1

    def _record_step(self, action: Any, reward: float, info: dict[str, Any]) -> None:
        self._record_poses(info)
        world_force = np.stack([info["force"][0], self.unwrapped.mirror.vector_to_slave(info["force"][1])])
        reference = info["reference"] if info["reference"] is not None else np.full(3, np.nan)
        self._buffer.add(
            scalar_step=1.0, desired=info["desired"], master=info["master"], slave=info["slave"],
            slave_mapped=info["slave_mapped"],
            reference=reference, intended=info["intended"], force_world=world_force, damping=info["damping"],
            stiffness=info["stiffness"], action=action, reward=reward, stopped=info["safety_stop"] is not None,
            **{f"reward_{term}": info[f"reward_{term}"] for term in TERMS})
        self._append_path_points(info)

    def _append_path_points(self, info: dict[str, Any]) -> None:
        mirror = self.unwrapped.mirror
        points = {"desired_master": info["desired"], "desired_slave": info["desired_slave"],
                  "master": info["master"], "slave": info["slave"], "intended_master": info["intended"][0],
                  "intended_slave": mirror.to_slave(info["intended"][1])}
        if info["reference"] is not None:
            points["reference"] = info["reference"]
        for name, point in points.items():
            self._buffer.add(**{f"path_{name}": point})

    # ------------------------------------------------------------------------------ sending
    def _flush(self) -> None:
        """Send the buffered rows as columns, one call per entity, then the paths as they stand."""
        if not len(self._buffer):
            return
        import rerun as rr

        buf = self._buffer
        times = buf.stacked("time")
        pose_index = [rr.TimeColumn(TIMELINE, duration=times), rr.TimeColumn(STEP_TIMELINE,
                                                                             sequence=buf.stacked("step").astype(int))]
        self._send_poses(pose_index, buf)
        if "scalar_step" in buf.rows:
            # Reset rows carry poses only; the scalars belong to the steps (the last len(rewards) rows).
            n = len(buf.rows["scalar_step"])
            index = [rr.TimeColumn(TIMELINE, duration=times[-n:]),
                     rr.TimeColumn(STEP_TIMELINE, sequence=buf.stacked("step").astype(int)[-n:])]
            self._send_forces(index, buf)
            self._send_errors(index, buf)
            self._send_gains_and_actions(index, buf)
            self._send_rewards(index, buf)
        self._send_paths(pose_index, buf)
        buf.clear()

    def _send_poses(self, index: list, buf: _StepBuffer) -> None:
        import rerun as rr

        xpos, xquat = buf.stacked("xpos"), _xyzw(buf.stacked("xquat"))
        for k, entity in enumerate(self._body_paths):
            self.stream.send_columns(entity, indexes=index,
                                     columns=rr.Transform3D.columns(translation=xpos[:, k], quaternion=xquat[:, k]))

    def _send_forces(self, index: list, buf: _StepBuffer) -> None:
        import rerun as rr

        force = buf.stacked("force_world")
        handles = np.stack([buf.stacked("master"), buf.stacked("slave")], axis=1)
        for r, arm in enumerate(layout.ROLES):
            self.stream.send_columns(f"world/forces/{arm}", indexes=index,
                                     columns=rr.Arrows3D.columns(origins=handles[:, r],
                                                                 vectors=force[:, r] * FORCE_ARROW_SCALE))

    def _send_scalars(self, entity: str, index: list, values: np.ndarray) -> None:
        import rerun as rr

        self.stream.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=values))

    def _send_errors(self, index: list, buf: _StepBuffer) -> None:
        desired, master, slave_mapped = buf.stacked("desired"), buf.stacked("master"), buf.stacked("slave_mapped")
        self._send_scalars("errors/master", index, 1e3 * metrics.error_norms(desired, master, ("DT", "master")))
        self._send_scalars("errors/master_slave", index,
                           1e3 * metrics.error_norms(master, slave_mapped, ("master", "slave")))
        reference = buf.stacked("reference")
        if np.all(np.isfinite(reference)):  # self protocols have no reference, hence no deviation
            deviation = metrics.error_norms(reference, master, ("RT", "master"))
            self._send_scalars("errors/deviation", index, 1e3 * deviation)
        handles = np.stack([master, slave_mapped], axis=1)
        self._send_scalars("errors/intention", index, 1e3 * metrics.intention_error_norms(buf.stacked("intended"),
                                                                                          handles))

    def _send_gains_and_actions(self, index: list, buf: _StepBuffer) -> None:
        damping, stiffness = buf.stacked("damping"), buf.stacked("stiffness")
        u_damping, u_stiffness = layout.gains_from_action(buf.stacked("action"))
        for r, arm in enumerate(layout.ROLES):
            self._send_scalars(f"gains/B/{arm}", index, damping[:, r])
            self._send_scalars(f"gains/K/{arm}", index, stiffness[:, r])
            self._send_scalars(f"fuzzy_U/dB/{arm}", index, u_damping[:, r])
            self._send_scalars(f"fuzzy_U/dK/{arm}", index, u_stiffness[:, r])

    def _send_rewards(self, index: list, buf: _StepBuffer) -> None:
        for term in TERMS:
            self._send_scalars(f"reward/{term}", index, buf.stacked(f"reward_{term}"))
        self._send_scalars("reward/total", index, buf.stacked("reward"))
        self._send_scalars("safety/stopped", index, buf.stacked("stopped"))

    def _send_paths(self, index: list, buf: _StepBuffer) -> None:
        """Each path as it stands at every buffered row, without resending its whole history.

        The rows since the last flush form one piece; ``world/paths/<name>`` holds, at each row, the
        piece up to that row, and the completed piece is logged once, at its last row's time, as
        ``world/paths/<name>/piece_<n>``. In latest-at order the viewer so shows the pieces done
        plus the current one: the whole path so far, at every step, for O(steps) data.
        """
        import rerun as rr

        last_time = float(buf.rows["time"][-1])
        self.stream.set_time(TIMELINE, duration=last_time)
        self.stream.set_time(STEP_TIMELINE, sequence=int(buf.rows["step"][-1]))
        for name in PATH_NAMES:
            if len(buf.rows.get(f"path_{name}", ())) != len(buf):
                continue  # no reference in the self protocols
            new = buf.stacked(f"path_{name}").astype(np.float32)
            join = self._path_joins.get(name)
            piece = new if join is None else np.concatenate([join[None], new])
            first = len(piece) - len(new)
            heads = _strip_batch([piece[:first + i + 1] for i in range(len(new))])
            self.stream.send_columns(f"world/paths/{name}", indexes=index,
                                     columns=rr.LineStrips3D.columns(strips=heads))
            if len(piece) > 1:
                self.stream.log(f"world/paths/{name}/piece_{self._path_pieces:05d}",
                                rr.LineStrips3D([piece], colors=[PATH_COLORS[name]], radii=[PATH_RADIUS]))
            self._path_joins[name] = piece[-1]
        self._path_pieces += 1

    def _event(self, time: float, text: str, level: str) -> None:
        import rerun as rr

        self.stream.set_time(TIMELINE, duration=time)
        self.stream.set_time(STEP_TIMELINE, sequence=self._step_now)
        self.stream.log("events", rr.TextLog(text, level=level))
