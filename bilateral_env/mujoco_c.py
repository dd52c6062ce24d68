"""MuJoCo's C functions called from compiled (numba) loops: mj_step's address and the call itself.

The bilateral env's substep loop (substeps.simulate_period) and the iPAM loop (ipam.loop.run_period)
step MuJoCo from compiled code, one compiled call per control period instead of one Python call per
physics step.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import mujoco
from llvmlite import ir
from numba import types
from numba.extending import intrinsic


def mujoco_function_address(name: str) -> int:
    """Address of a function of the MuJoCo library that the Python bindings have loaded (the same
    shared object, so the same global state; checked by asking it its version)."""
    folder = Path(mujoco.__file__).parent
    candidates = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib")) \
        + sorted(folder.glob("mujoco*.dll"))
    if not candidates:
        raise ImportError(f"no MuJoCo shared library next to the bindings in {folder}; compiled loops "
                          "(substeps.simulate_period, ipam.loop.run_period) call mj_step from it")
    library = ctypes.CDLL(str(candidates[0]))
    library.mj_version.restype = ctypes.c_int
    if library.mj_version() != mujoco.mj_version():
        raise ImportError(f"{candidates[0]} is MuJoCo {library.mj_version()}, the bindings are "
                          f"{mujoco.mj_version()}: the compiled loops would call the wrong library")
    return ctypes.cast(getattr(library, name), ctypes.c_void_p).value


MJ_STEP = mujoco_function_address("mj_step")


@intrinsic
def call_model_data(typingctx, function, model, data):
    """Call ``void f(const mjModel*, mjData*)`` at address ``function`` (addresses as integers): a plain
    C call, so the compiled function caches (a ctypes global would not). The callee writes MjData
    arrays that the caller holds as NumPy views; that is sound because numba treats the call as opaque
    and does not mark array arguments noalias (do not compile these kernels with no_alias)."""
    sig = types.void(types.uintp, types.uintp, types.uintp)

    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        fn_type = ir.FunctionType(ir.VoidType(), [ptr, ptr])
        fn = builder.inttoptr(args[0], fn_type.as_pointer())
        builder.call(fn, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
        return context.get_dummy_value()

    return sig, codegen
