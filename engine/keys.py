"""A cached episode's key: its config and the bytes of the files the episode reads, nothing else.

An episode of ``env_id`` under a policy reads the env's config files (``bilateral_env.config_files_of``:
the world's and its patient's score) and the policy's (``controllers.registry.files_read``: fuzzy.yaml for
fuzzy, the searched references for best_fixed and oracle, an agent's zip, the VecNormalize statistics
beside a plain SB3 zip and fuzzy.yaml under a residual agent). :func:`episode_key` hashes the canonical
JSON of the episode's config with the digest of exactly those files, so editing an agent's training
YAML or another policy's config re-keys no episode, while editing a file the episode reads re-keys it
(tests/test_experiment.py traces the files an episode opens against this list).

Stores written before these keys (every file under bilateral_env/configs/ entered every key) stay
readable: :func:`legacy_key` is that key, and a store's episode under it is valid exactly when no config
file changed since it was written, which is what it hashed (engine/experiment.py reads it there).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from bilateral_env import config_files_of, references_of
from bilateral_env.config import CONFIG_DIR
from controllers import registry

KEY_LENGTH = 16  # hex digits of the sha256 used in file names


def episode_key(config: Any, files_digest: str) -> str:
    """The episode's hash: sha256 of the canonical JSON of its config (a dataclass) and the digest of the
    files it reads."""
    canonical = json.dumps({"episode": dataclasses.asdict(config), "configs": files_digest},
                           sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:KEY_LENGTH]


def episode_files(env_id: str, policy_spec: str) -> tuple[Path, ...]:
    """The files an episode of ``env_id`` under ``policy_spec`` reads, sorted: the env's and the policy's."""
    env_files = (CONFIG_DIR / name for name in config_files_of(env_id))
    return tuple(sorted({*env_files, *registry.files_read(policy_spec, references_of(env_id))}))


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def model_sha256(spec: str) -> str:
    """The digest of a policy file's bytes (an episode config's ``policy_sha256``); "" for a registered
    name, whose parameters are its code and the config files it reads."""
    return file_sha256(Path(spec)) if registry.is_file_spec(spec) else ""


def files_digest(paths: Iterable[Path]) -> str:
    """sha256 over the names and bytes of the files (names relative to the package's configs/ where
    they are in it), so that a changed byte or another file changes it."""
    return _named_digest({_file_name(Path(p)): Path(p) for p in paths})


def _file_name(path: Path) -> str:
    return path.relative_to(CONFIG_DIR).as_posix() if path.is_relative_to(CONFIG_DIR) else str(path.resolve())


def folder_digest(config_dir: Path = CONFIG_DIR) -> str:
    """The digest of every file under ``config_dir``, named relative to it."""
    return _named_digest({path.relative_to(config_dir).as_posix(): path
                          for path in config_dir.rglob("*") if path.is_file()})


def legacy_folder_digest() -> str:
    """The digest the stores before :func:`episode_files` keyed every episode with: every file under the
    package's configs/ as it was laid out then, the agents' YAML inside it (configs/agents/, since moved
    to agents/configs/, the agents' layer; located, not imported: engine sits below agents)."""
    files = {path.relative_to(CONFIG_DIR).as_posix(): path for path in CONFIG_DIR.rglob("*") if path.is_file()}
    agents = importlib.util.find_spec("agents")
    moved = Path(agents.origin).parent / "configs" if agents is not None and agents.origin else None
    if moved is not None and moved.is_dir():
        files |= {f"agents/{path.relative_to(moved).as_posix()}": path for path in moved.rglob("*") if path.is_file()}
    return _named_digest(files)


def _named_digest(files: dict[str, Path]) -> str:
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name].read_bytes() + b"\0")
    return h.hexdigest()


def legacy_key(config: Any, digest_of_folder: str) -> str:
    """The key an episode had when every config file entered it (:func:`legacy_folder_digest`)."""
    return episode_key(config, digest_of_folder)


class Digests:
    """The digests of a run's file sets, each taken once (so that a file edited during the run re-keys
    nothing mid-run) and checked again at the end (:meth:`changed`)."""

    def __init__(self) -> None:
        self._taken: dict[tuple[Path, ...], str] = {}
        self._folder: str | None = None

    def of(self, files: tuple[Path, ...]) -> str:
        if files not in self._taken:
            self._taken[files] = files_digest(files)
        return self._taken[files]

    def folder(self) -> str:
        if self._folder is None:
            self._folder = legacy_folder_digest()
        return self._folder

    def changed(self) -> list[Path]:
        """The files of every set whose digest differs now (a set's digest does not say which file)."""
        return sorted({path for files, digest in self._taken.items() if files_digest(files) != digest
                       for path in files})
