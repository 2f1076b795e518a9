"""The generated models the runtime can run, by name (``rpcsym models``; ``Rotorcraft(params, model=NAME)``).

The derivation (``derive/``) writes one module ``rpcsym.generated.NAME`` per declared model, with the
constants ``PARAMETERS`` (the parameter names it takes, in argument order), ``STATES`` (generalised
coordinates, row order), ``INPUTS``, ``OPTIONS``, ``CYCLIC`` (coordinates that enter only through their
rates) and ``matrices(p)``, plus ``rpcsym.generated.NAME_derivatives`` with ``derivatives(p)``, and an
index ``rpcsym.generated.models`` (``MODELS = {name: {"options", "states", "parameters", "cyclic",
"description"}}``, ``DEFAULT``). When the index is absent (a tree generated before model declarations
existed) the two built-in variants ``rigid`` and ``residualized`` are described from their modules'
constants.

The catalogue (:func:`available_models`) is built once per index module (a test that installs another index
gets its own), and :func:`evaluate` runs the compiled kernel of ``NAME_derivatives`` for one parameter set where it
is available (the matrices bit for bit those of ``NAME.matrices``, the derivatives with them), else the
pure-Python kernel of ``NAME.matrices``.
"""
from __future__ import annotations

import difflib
import importlib
import sys
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Mapping

import numpy as np

__all__ = ["ModelInfo", "DEFAULT_MODEL", "BUILTIN_MODELS", "available_models", "model_info", "model_module",
           "derivatives_module", "check_model_name", "resolve_model", "as_model_name", "unused_parameters",
           "evaluate"]

#: The model used when none is named (the paper's Table 3 model).
DEFAULT_MODEL = "residualized"
#: The variants that exist in every generated tree (Table 2 and Table 3 models).
BUILTIN_MODELS: tuple[str, ...] = ("rigid", "residualized")
_BUILTIN_DESCRIPTION = {
    "rigid": "Table 2 model: rigid control chain, pitched root flexure, 6 DOF, uniform inflow, seat = roll + recoil",
    "residualized": "Table 3 model: statically residualized blade pitch, pitched root flexure, 6 DOF, "
                    "uniform inflow, seat = roll + recoil",
}
#: Model names of earlier releases, with what became of them (docs/model.md sec. 16, 17).
RETIRED_MODELS: dict[str, str] = {
    "recoil": "the seat recoil is in every model since docs/model.md sec. 17 (use 'residualized'; "
              "'seat_roll_only' is the model without it)",
    "residualized_flexure": "the pitched root flexure is in every model since docs/model.md sec. 17 (use "
                            "'residualized'; 'residualized_uncoupled' is the model without it)",
}
_PACKAGE = "rpcsym.generated"


@dataclass(frozen=True)
class ModelInfo:
    """What one generated model is: name, options, coordinates and the parameters it takes.

    Attributes
    ----------
    name : str
    description : str
    options : dict
        Option name -> value (``derive/models.py``).
    states : tuple of str
        Generalised coordinates q, in the row order of M, C, K.
    parameters : tuple of str
        Parameter names of ``matrices(p)``, in argument order.
    cyclic : tuple of str
        Coordinates whose K column is structurally zero (attitude angles, translations, inflow potentials).
    """

    name: str
    description: str
    options: Mapping[str, str]
    states: tuple[str, ...]
    parameters: tuple[str, ...]
    cyclic: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """Plain ``dict`` (JSON)."""
        return {"name": self.name, "description": self.description, "options": dict(self.options),
                "states": list(self.states), "parameters": list(self.parameters), "cyclic": list(self.cyclic)}


def _index() -> ModuleType | None:
    hit = sys.modules.get(_PACKAGE + ".models")
    if hit is not None:
        return hit
    try:
        return importlib.import_module(_PACKAGE + ".models")
    except ModuleNotFoundError as exc:
        if exc.name != _PACKAGE + ".models":
            raise
        return None


def _builtin(name: str) -> ModelInfo:
    mod = importlib.import_module(f"{_PACKAGE}.{name}")
    options = dict(getattr(mod, "OPTIONS", None) or {"pitch": name})
    cyclic = tuple(getattr(mod, "CYCLIC", ("alpha_x", "alpha_y")))
    return ModelInfo(name, _BUILTIN_DESCRIPTION.get(name, getattr(mod, "__doc__", "") or ""), options,
                     tuple(mod.STATES), tuple(mod.PARAMETERS), cyclic)


#: (index module, its catalogue): rebuilt only when another index module is installed
_CATALOGUE: tuple[ModuleType | None, dict[str, ModelInfo]] | None = None


def _catalogue() -> dict[str, ModelInfo]:
    global _CATALOGUE
    index = _index()
    if _CATALOGUE is not None and _CATALOGUE[0] is index:
        return _CATALOGUE[1]
    if index is None:
        out = {n: _builtin(n) for n in BUILTIN_MODELS}
    else:
        out = {name: ModelInfo(name, str(d.get("description", "")), dict(d.get("options", {})),
                               tuple(d["states"]), tuple(d["parameters"]), tuple(d.get("cyclic", ())))
               for name, d in index.MODELS.items()}
    _CATALOGUE = (index, out)
    return out


def available_models() -> dict[str, ModelInfo]:
    """Every model of the generated tree, ``name -> ModelInfo``, in declaration order."""
    return dict(_catalogue())


def check_model_name(name: str) -> str:
    """``name`` if it is a generated model, else ``ValueError`` listing the models and the closest one."""
    models = _catalogue()
    if isinstance(name, str) and name in models:
        return name
    hit = difflib.get_close_matches(str(name), list(models), n=1, cutoff=0.4)
    hint = f"; did you mean {hit[0]!r}?" if hit else ""
    if name in RETIRED_MODELS:
        hint = f": retired, {RETIRED_MODELS[name]}"
    raise ValueError(f"unknown model {name!r}{hint} (models: {', '.join(models)})")


def resolve_model(model: str | None = None, residualize: bool | None = None) -> str:
    """The model name given ``model`` and the older switch ``residualize``.

    ``residualize=False`` means ``model="rigid"`` and ``residualize=True`` ``model="residualized"``; giving
    both is allowed only when they agree. Neither: :data:`DEFAULT_MODEL`.

    Raises
    ------
    ValueError
        Unknown model name, or ``residualize`` contradicting ``model``.
    """
    if residualize is not None:
        implied = "residualized" if residualize else "rigid"
        if model is not None and model != implied:
            raise ValueError(f"model {model!r} contradicts residualize={bool(residualize)} "
                             f"(which means model {implied!r}); give one of them")
        model = implied
    if model is None:
        index = _index()
        model = getattr(index, "DEFAULT", DEFAULT_MODEL) if index is not None else DEFAULT_MODEL
    return check_model_name(model)


def as_model_name(model: str | bool | None) -> str:
    """A model name from a name, ``None`` (the default) or the older ``residualize`` bool."""
    if isinstance(model, bool):
        return resolve_model(None, model)
    return resolve_model(model)


def model_info(name: str) -> ModelInfo:
    """The :class:`ModelInfo` of one model (``ValueError`` for an unknown name)."""
    return _catalogue()[check_model_name(name)]


def _module(full: str) -> ModuleType:
    hit = sys.modules.get(full)
    return hit if hit is not None else importlib.import_module(full)


def model_module(name: str) -> ModuleType:
    """The generated module ``rpcsym.generated.NAME`` (``matrices(p)`` and the constants)."""
    return _module(f"{_PACKAGE}.{check_model_name(name)}")


def derivatives_module(name: str) -> ModuleType:
    """The generated module ``rpcsym.generated.NAME_derivatives`` (``derivatives(p)``)."""
    return _module(f"{_PACKAGE}.{check_model_name(name)}_derivatives")


def evaluate(name: str, p: np.ndarray) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...] | None]:
    """``(M, C, K, B, D)`` of model ``name`` at one parameter vector ``p`` (its ``PARAMETERS`` order), and their
    derivatives where they come free.

    Where the compiled kernel of ``NAME_derivatives`` runs (``KERNEL == "native"``, see ``generated/_native.py``)
    it gives every matrix and derivative in one call (the matrices bit for bit those of ``NAME.matrices``), and
    both are returned; otherwise (no compiler, ``RPCSYM_NATIVE=0``, a module without the fused kernel) the
    pure-Python kernel ``NAME.matrices`` runs and the derivatives are ``None`` (``NAME_derivatives.derivatives``
    computes them on demand). For a batch of parameter sets ``NAME.matrices`` (numpy, vectorised) is the faster
    path: call it directly.
    """
    name = check_model_name(name)
    der = sys.modules.get(f"{_PACKAGE}.{name}_derivatives")
    if der is None:
        try:
            der = importlib.import_module(f"{_PACKAGE}.{name}_derivatives")
        except ModuleNotFoundError:
            der = None
    fused = getattr(der, "matrices_and_derivatives", None)
    if fused is not None:
        kernel = getattr(der, "KERNEL", None)
        if kernel == "native":
            return fused(p)
        if kernel is None:  # first evaluation: this call resolves the kernel (and builds it if needed)
            return fused(p)
    return _module(f"{_PACKAGE}.{name}").matrices(p), None


def unused_parameters(names, model: str, always_used=()) -> list[str]:
    """Those of ``names`` that some generated model takes but ``model`` does not (they have no effect on it).

    Parameters that no model takes (trim inputs, loop gearings) are never reported, nor those in
    ``always_used`` (e.g. the trim inputs, which act through the trim outputs).
    """
    models = _catalogue()
    own = set(models[check_model_name(model)].parameters)
    anywhere = set().union(*(set(m.parameters) for m in models.values()))
    return [n for n in names if n in anywhere and n not in own and n not in set(always_used)]
