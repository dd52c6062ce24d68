"""The one table of policy names: a name -> its constructor, and a file suffix -> the loader of such files.

Every command resolves a policy spec (``--policy``, ``--policies``, a config's teacher) through
:func:`make_policy`, as Gymnasium's registry resolves env ids: an entry point is a callable or a string
``"module:attr"``, imported only when the policy is made. A name's constructor takes the episode family
and the patient whose references apply (``patient``: "v1" the adaptive patient's, "v2" the spastic
patient's, configs/references*.yaml); the constant and observation-only policies take neither. The
layer that reads a policy file registers its suffix: ``engine.agent_file`` the agents' ``.zip``.

The flags of an entry say which name lists derive from it (:func:`names`): ``baseline``, the
non-learned schedulers that ``compare`` runs beside the agents; ``reference``, the benchmark's
reference policies (its normalisation's ends and the best fixed gains); ``per_family``, a reference
searched per episode family, which needs ``family``; ``benchmark``, the position in the benchmark's
default policies (None: not run by default). ``reads``: the config files (names in the package's
configs/) a policy of the entry reads for a patient, so that a cached episode's key covers them
(engine/keys.py); a file loader's ``reads`` gives the files that loading a given file reads.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

PATIENTS = ("v1", "v2")   # whose references a per-family policy takes: bilateral_env.references_of


@dataclass(frozen=True)
class PolicyEntry:
    name: str
    entry_point: str | Callable[..., Any]   # called with (family, patient) if per_family, else with nothing
    per_family: bool = False
    baseline: bool = False
    reference: bool = False
    benchmark: int | None = None
    reads: tuple[str, ...] | Callable[[str], tuple[str, ...]] = ()   # config names, or patient -> names

    def config_files(self, patient: str) -> tuple[str, ...]:
        return self.reads(patient) if callable(self.reads) else self.reads

    def make(self, family: str | None, patient: str) -> Any:
        constructor = resolve(self.entry_point)
        if not self.per_family:
            return constructor()
        if family is None:
            raise ValueError(f"reference policy {self.name!r} is per episode family: give family= (one of the "
                             "bilateral_env.FAMILIES)")
        return constructor(family, patient)


_POLICIES: dict[str, PolicyEntry] = {}
_LOADERS: dict[str, str | Callable[[Path], Any]] = {}
_LOADER_READS: dict[str, Callable[[Path], tuple[Path, ...]]] = {}


def resolve(entry_point: str | Callable[..., Any]) -> Callable[..., Any]:
    """The callable an entry point names (``"module:attr"``), or the entry point itself."""
    if callable(entry_point):
        return entry_point
    module, _, attr = entry_point.partition(":")
    return getattr(importlib.import_module(module), attr)


def register(name: str, entry_point: str | Callable[..., Any], *, per_family: bool = False, baseline: bool = False,
             reference: bool = False, benchmark: int | None = None,
             reads: tuple[str, ...] | Callable[[str], tuple[str, ...]] = ()) -> None:
    """Add a policy name; a name registered twice is an error (one name, one policy)."""
    if name in _POLICIES:
        raise ValueError(f"policy {name!r} is already registered (as {_POLICIES[name].entry_point!r})")
    if name.endswith(tuple(_LOADERS)):
        raise ValueError(f"policy name {name!r} ends in a registered file suffix {sorted(_LOADERS)}")
    _POLICIES[name] = PolicyEntry(name, entry_point, per_family, baseline, reference, benchmark, reads)


def register_loader(suffix: str, loader: str | Callable[[Path], Any],
                    reads: Callable[[Path], tuple[Path, ...]] = lambda path: (path,)) -> None:
    """Policies saved in files ending in ``suffix`` are read by ``loader(path)``, which reads the files
    ``reads(path)``; registering the same loader again is harmless (a module imported twice), another one
    for the suffix an error."""
    if _LOADERS.get(suffix, loader) != loader:
        raise ValueError(f"file suffix {suffix!r} already has the loader {_LOADERS[suffix]!r}")
    _LOADERS[suffix] = loader
    _LOADER_READS[suffix] = reads


def entry(name: str) -> PolicyEntry:
    if name not in _POLICIES:
        raise ValueError(f"unknown policy {name!r}; registered: {sorted(_POLICIES)}")
    return _POLICIES[name]


def names(*, baseline: bool | None = None, reference: bool | None = None,
          per_family: bool | None = None) -> tuple[str, ...]:
    """The registered names, in registration order, with the given flags (None: either)."""
    wanted = {"baseline": baseline, "reference": reference, "per_family": per_family}
    return tuple(e.name for e in _POLICIES.values()
                 if all(v is None or getattr(e, k) == v for k, v in wanted.items()))


def benchmark_defaults() -> tuple[str, ...]:
    """The benchmark's default policies, in their order (``benchmark`` of each entry)."""
    ranked = sorted((e.benchmark, e.name) for e in _POLICIES.values() if e.benchmark is not None)
    return tuple(name for _, name in ranked)


def is_file_spec(spec: str | os.PathLike) -> bool:
    """Whether a spec names a policy file (a registered suffix) rather than a registered name."""
    return os.fspath(spec).endswith(tuple(_LOADERS)) if _LOADERS else False


def files_read(spec: str | os.PathLike, patient: str = "v1") -> tuple[Path, ...]:
    """The files a policy of ``spec`` reads for ``patient``: its entry's config files in the package's
    configs/, or what its file's loader reads."""
    from bilateral_env.config import CONFIG_DIR

    text = os.fspath(spec)
    for suffix, reads in _LOADER_READS.items():
        if text.endswith(suffix):
            return tuple(reads(Path(text)))
    return tuple(CONFIG_DIR / name for name in entry(text).config_files(patient))


def make_policy(spec: str | os.PathLike, family: str | None = None, patient: str = "v1") -> Any:
    """A policy from a spec: a registered name (:func:`names`) or the path of a file with a registered
    suffix. Raises ValueError for an unknown spec, a per-family name without ``family`` or a patient
    not in PATIENTS, FileNotFoundError for a missing file; the file's loader names what is wrong with it."""
    text = os.fspath(spec)
    if patient not in PATIENTS:
        raise ValueError(f"patient must be 'v1' (the adaptive patient's references) or 'v2' (the spastic "
                         f"patient's), got {patient!r}")
    if text in _POLICIES:
        return _POLICIES[text].make(family, patient)
    for suffix, loader in _LOADERS.items():
        if text.endswith(suffix):
            if not Path(text).is_file():
                raise FileNotFoundError(f"policy model file not found: {text}")
            return resolve(loader)(Path(text))
    files = f" or a path to a policy file ending in {' / '.join(sorted(_LOADERS))}" if _LOADERS else ""
    raise ValueError(f"unknown policy {text!r}: expected one of {sorted(_POLICIES)}{files}")


def _family_reference(name: str, family: str, patient: str) -> Any:
    from controllers import references

    make = references.make_spastic_reference if patient == "v2" else references.make_reference
    return make(name, family)


def searched_file(patient: str) -> tuple[str, ...]:
    """The config file of the patient's searched references (what best_fixed and the oracle read)."""
    from controllers.references import SEARCHED_FILES

    return (SEARCHED_FILES[patient],)


def best_fixed(family: str, patient: str = "v1") -> Any:
    """The constant gains that scored best on the family's training patients (references*.yaml)."""
    return _family_reference("best_fixed", family, patient)


def oracle(family: str, patient: str = "v1") -> Any:
    """The privileged scheduler of the family's searched table (references*.yaml)."""
    return _family_reference("oracle", family, patient)


# The controllers' policies. The order is compare's (fuzzy, its reference, first); ``benchmark`` the
# benchmark's (the constants from U = -1 up, the best fixed gains, fuzzy, the oracle).
register("fuzzy", "controllers.baselines:FuzzyGainScheduler", baseline=True, benchmark=4, reads=("fuzzy.yaml",))
register("fixed", "controllers.baselines:FixedGainAdmittance", baseline=True)
register("stiff", "controllers.baselines:StiffPositionControl", baseline=True, reference=True, benchmark=2)
register("limp", "controllers.baselines:LimpAdmittance", baseline=True, reference=True, benchmark=0)
register("nominal", "controllers.baselines:NominalAction", baseline=True, reference=True, benchmark=1)
register("best_fixed", best_fixed, per_family=True, reference=True, benchmark=3,
         reads=searched_file)
register("oracle", oracle, per_family=True, reference=True, benchmark=5, reads=searched_file)
