"""numba's on-disk kernel cache, cleared when any source of the package changes.

numba decides that a cached kernel is still valid by the decorated function's own file alone, but a
kernel carries the machine code of the compiled functions it calls from other modules (substeps'
simulate_period compiles spasticity.spastic_torques and the patient's tick into itself). After an edit
of a callee the caller's cache goes on running the old callee. Measured: a checkout whose substeps cache
predated edits of spasticity.py and patient.py ran BilateralActive-v2 rollouts that a fresh compile of
the same sources does not reproduce (the v0 and v1 ids agreed). So the package keeps a hash of all its
``.py`` files beside the caches and removes every cached kernel of the package when the hash differs:
the next call recompiles (about 20 s) from the sources as they are.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE = Path(__file__).parent
STAMP = "kernel_sources.sha256"
KERNEL_FILES = ("*.nbi", "*.nbc")   # numba's index and data files


def source_hash(package: Path = PACKAGE) -> str:
    """SHA-256 over every ``.py`` file of ``package`` (names and contents, in a fixed order)."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def clear_stale_kernels(package: Path = PACKAGE) -> bool:
    """Remove the cached kernels under ``package`` when its sources changed since the stamp was written,
    then write the stamp; True when it removed them. A read-only install (no stamp can be written) is
    left to numba, which then caches in its own user directory."""
    current = source_hash(package)
    stamp = package / "__pycache__" / STAMP
    try:
        if stamp.read_text() == current:
            return False
    except OSError:
        pass
    for cache in package.rglob("__pycache__"):
        for pattern in KERNEL_FILES:
            for path in cache.glob(pattern):
                try:
                    path.unlink()
                except FileNotFoundError:   # another process cleared it first
                    pass
                except OSError:
                    return False
    try:
        stamp.parent.mkdir(exist_ok=True)
        temporary = stamp.with_name(f"{STAMP}.{os.getpid()}.tmp")
        temporary.write_text(current)
        os.replace(temporary, stamp)
    except OSError:
        return False
    return True
