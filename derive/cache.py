"""A cache of the derived symbolic models, so that one test run derives each model at most once.

``python -m derive`` (with or without ``--check``, ``--check-fast`` or ``--model``) stores every model it derives
(:class:`derive.assemble.Model`) and the per-blade loads it derived in ``.derive_cache/models-<key>/`` at the
repository root, one pickle per model (``<name>.pickle``) and per set of ``"loads"``-stage options
(``loads-<digest>.pickle``), where ``<key>`` is the sha256 of the derivation sources
(:func:`derive.codegen.inputs_hash`) and the sympy version. :func:`model` returns a model from the cache when
its file exists for the current key, and derives (and stores) that one model otherwise; :func:`cached_names`
says which models a test run can have for free. A stale cache is never used: any change to ``derive/``, its
templates or the parameter registry changes the key (the folders of other keys are deleted on the next store).
Writes are atomic (a temporary file renamed into place), so concurrent runs cannot read half a file.
"""
from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DIRECTORY = ROOT / ".derive_cache"


def key() -> str:
    """Cache key: inputs hash and sympy version."""
    import sympy

    from .codegen import inputs_hash

    return f"{inputs_hash()[:32]}-sympy{sympy.__version__}"


def path() -> Path:
    """The cache folder of the current derivation sources."""
    return DIRECTORY / f"models-{key()}"


def _loads_file(folder: Path, loads_key) -> Path:
    return folder / f"loads-{hashlib.sha256(repr(tuple(loads_key)).encode()).hexdigest()[:16]}.pickle"


def timings() -> dict:
    """CPU times of the last derivation (``{task: {"cpu": s, ...}}``), to schedule the longest tasks first."""
    try:
        return json.loads((DIRECTORY / "timings.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def _write(target: Path, value) -> None:
    fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def store(models: dict, loads: dict, times: dict | None = None) -> Path | None:
    """Store derived models and loads for the current key (added to what is there); returns the folder (None
    if not writable). ``times`` (per task) are merged into ``timings.json``."""
    folder = path()
    try:
        DIRECTORY.mkdir(exist_ok=True)
        if times:
            merged = {**timings(), **times}
            (DIRECTORY / "timings.json").write_text(json.dumps(merged, indent=1, sort_keys=True), encoding="utf-8")
        for old in DIRECTORY.glob("models-*"):
            if old != folder:
                shutil.rmtree(old, ignore_errors=True) if old.is_dir() else old.unlink(missing_ok=True)
        folder.mkdir(exist_ok=True)
        current = key()
        for name, model in models.items():
            _write(folder / f"{name}.pickle", {"key": current, "model": model})
        for loads_key, value in loads.items():
            _write(_loads_file(folder, loads_key), {"key": current, "loads_key": loads_key, "loads": value})
    except OSError:
        return None
    return folder


def _read(target: Path):
    try:
        with open(target, "rb") as fh:
            data = pickle.load(fh)
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError):
        return None
    return data if isinstance(data, dict) and data.get("key") == key() else None


def cached_names() -> list[str]:
    """The declared models that the cache holds for the current derivation sources (declaration order)."""
    from . import models as declared

    folder = path()
    return [m.name for m in declared.MODELS if (folder / f"{m.name}.pickle").exists()]


def load_model(name: str):
    """The cached model ``name`` for the current key (also restoring its per-blade loads into
    :data:`derive.assemble._LOADS_CACHE` where they are cached), or None."""
    from . import models as declared
    from .assemble import _LOADS_CACHE

    data = _read(path() / f"{name}.pickle")
    if data is None:
        return None
    loads_key = declared.load_key(declared.get(name).resolved())
    if loads_key not in _LOADS_CACHE:
        hit = _read(_loads_file(path(), loads_key))
        if hit is not None:
            _LOADS_CACHE[loads_key] = hit["loads"]
    return data["model"]


def models(names=None, verbose: bool = False) -> dict:
    """The declared models ``names`` (default every one), each from the cache if it is fresh, the others derived
    now in one go (and stored).

    Also fills the per-blade loads cache of :mod:`derive.assemble` for them, so ``derive.assemble.loads()``
    costs nothing afterwards for their options.
    """
    from . import models as declared
    from .assemble import _LOADS_CACHE

    names = [m.name for m in declared.MODELS] if names is None else [declared.get(n).name for n in names]
    found = {n: m for n in names if (m := load_model(n)) is not None}
    missing = [n for n in names if n not in found]
    for n in missing:  # their loads may be cached (derived for another model with the same loads options)
        loads_key = declared.load_key(declared.get(n).resolved())
        if loads_key not in _LOADS_CACHE and (hit := _read(_loads_file(path(), loads_key))) is not None:
            _LOADS_CACHE[loads_key] = hit["loads"]
    if missing:
        from .__main__ import derive_models

        _, _, derived, times = derive_models(missing, verbose=verbose)
        store(derived, dict(_LOADS_CACHE), times)
        found.update(derived)
    return {n: found[n] for n in names}


def model(name: str, verbose: bool = False):
    """One declared model, from the cache if it is fresh, else derived now (that model only) and stored."""
    return models([name], verbose)[name]
