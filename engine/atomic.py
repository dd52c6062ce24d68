"""Atomic writes: a reader, or a crash, never sees half a file or half a checkpoint directory.

The one writer of the results, reports, run records and agent files (benchmarks/, agents/), and the one
check of an output path given on the command line (:func:`check_output_dir`, :func:`check_output_file`),
made before any work so that a bad path costs nothing.

A file being written is a hidden temporary beside its target, named with the writer's process id
(``.<name>.<pid>.<random>.tmp``), so that whoever kills a writer can remove exactly what it left
(:func:`remove_temporaries`) without touching another writer's.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from bilateral_env.config import UserError


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that ``path`` holds either its old content or all of ``data``."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary sibling of ``path`` for a writer to fill (named ``.<stem>.<random>.tmp<suffix>``:
    the same suffix, for writers such as ffmpeg that choose the format by it); on success it replaces
    ``path``, on an exception it is removed and ``path`` is left as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # The writer's pid in the name: an interrupted run removes a killed worker's temporaries only.
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.{os.getpid()}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    os.chmod(tmp, 0o644)  # mkstemp's 0600 would hide results from other users
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def remove_temporaries(directory: Path, pid: int) -> list[Path]:
    """Remove the temporaries that process ``pid``, killed while writing, left under ``directory``."""
    left = sorted(Path(directory).rglob(f".*.{pid}.*.tmp*"))
    for path in left:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
    return left


@contextlib.contextmanager
def atomic_directory(path: Path) -> Iterator[Path]:
    """Yield an empty temporary sibling of ``path`` (named ``.<name>.tmp``) to fill; on success it
    replaces ``path``, on an exception it is removed and ``path`` is left as it was."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    shutil.rmtree(path, ignore_errors=True)
    os.replace(tmp, path)


def check_output_dir(path: str | Path, flag: str) -> Path:
    """``path`` as a folder to write in, or UserError naming ``flag`` and why it cannot be one: a part of
    it is a file, or its nearest existing folder refuses a new file. Creates nothing."""
    path = Path(path)
    _check_writable_folder(path, path, flag)
    return path


def check_output_file(path: str | Path, flag: str) -> Path:
    """``path`` as a file to write, or UserError naming ``flag`` and why not (see check_output_dir)."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{flag} {path}: is a folder, not a file")
    _check_writable_folder(path.parent, path, flag)
    return path


def _check_writable_folder(folder: Path, given: Path, flag: str) -> None:
    existing = folder
    while not os.path.lexists(existing) and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise UserError(f"{flag} {given}: {existing} is a file, not a folder")
    try:  # the only sure test (root passes os.access; /proc refuses files to root too)
        fd, probe = tempfile.mkstemp(dir=existing, prefix=".bilateral-bench-probe.")
    except OSError as exc:
        raise UserError(f"{flag} {given}: cannot create a file in {existing} ({exc.strerror})") from exc
    os.close(fd)
    os.unlink(probe)
