"""MjData as a compiled loop reads it: the constraint rows through mjData's own pointers.

The Python bindings hand out a new NumPy view of ``efc_force`` on each access (its rows move in the
arena as constraints come and go), and each call from Python into a compiled function costs more than
a tick of this model's physics. So the iPAM loop runs a whole period in one compiled call
(loop.run_period), which steps MuJoCo itself (bilateral_env/mujoco_c.py) and reads the constraint
rows through mjData's own pointers: a live view of mjData's pointer table (its field order from the
installed MuJoCo's mjdata.h) and of the arena they point into. The layout is verified against the bindings' own views
when it is built; a MuJoCo whose layout differs raises instead of reading the wrong memory.
"""

from __future__ import annotations

import ctypes
import functools
import re
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

POINTER_FIELD = re.compile(r"^\s+\w+\*\s+(\w+);")
FIRST_POINTER = "buffer"   # mjData's pointer table begins here (mjdata.h)


class RawData(NamedTuple):
    """What the compiled loop needs of one MjData (views stay valid for the MjData's life)."""

    pointers: np.ndarray     # uint64, mjData's pointer table from ``buffer`` on (live)
    arena_f64: np.ndarray    # the arena as float64 (live)
    arena_i32: np.ndarray    # the arena as int32 (live)
    arena_address: int
    efc_type: int            # slots in ``pointers``
    efc_id: int
    efc_force: int


@functools.cache
def _pointer_fields() -> tuple[str, ...]:
    header = Path(mujoco.__file__).parent / "include" / "mujoco" / "mjdata.h"
    if not header.is_file():
        raise RuntimeError(f"mujoco {mujoco.__version__}: {header} is missing; the iPAM loop needs it")
    text = header.read_text()
    body = text[text.index("typedef struct mjData_"):text.index("} mjData;")]
    names = [m.group(1) for m in map(POINTER_FIELD.match, body.splitlines()) if m]
    return tuple(names[names.index(FIRST_POINTER):])


def raw_data(model: mujoco.MjModel, data: mujoco.MjData) -> RawData:
    """The live views of ``data`` (RuntimeError where mjdata.h's layout does not match the bindings')."""
    names = _pointer_fields()
    # The table follows solver_fwdinv (the last inline array before it) and is len(names) pointers long,
    # so this many bytes from there lie inside mjData and hold the table's start (qvel: its 4th entry).
    scan = np.frombuffer(ctypes.string_at(data.solver_fwdinv.ctypes.data, 8 * len(names)), np.uint64)
    qvel_slots = np.flatnonzero(scan == data.qvel.ctypes.data)
    if len(qvel_slots) != 1:
        raise RuntimeError(f"mujoco {mujoco.__version__}: mjData's qvel pointer not found once ({qvel_slots})")
    start = data.solver_fwdinv.ctypes.data + 8 * (int(qvel_slots[0]) - names.index("qvel"))
    pointers = np.ctypeslib.as_array((ctypes.c_uint64 * len(names)).from_address(start))
    for name in ("qpos", "qvel", "ctrl", "site_xpos", "efc_type", "efc_id", "efc_force"):
        if int(pointers[names.index(name)]) != getattr(data, name).ctypes.data:
            raise RuntimeError(f"mujoco {mujoco.__version__}: mjData.{name} is not where mjdata.h puts it")
    arena = int(pointers[names.index("arena")])
    return RawData(pointers, np.ctypeslib.as_array((ctypes.c_double * (model.narena // 8)).from_address(arena)),
                   np.ctypeslib.as_array((ctypes.c_int32 * (model.narena // 4)).from_address(arena)), arena,
                   names.index("efc_type"), names.index("efc_id"), names.index("efc_force"))
