"""Which kernel evaluates a model's matrices and derivatives (``rpcsym models``): the compiled C kernel or the
Python one, and why.

The choice is made once per model by the generated loader (``generated/_native.py``, through the model's
``<model>_derivatives`` module): this module only reads its result, ``KERNEL`` and ``NATIVE_ERROR``, after
one evaluation at the nominal parameters.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

__all__ = ["cache_folder", "kernel_status", "kernel_line"]


def cache_folder() -> Path:
    """Where the compiled kernels are cached: ``$RPCSYM_CACHE``, else ``$XDG_CACHE_HOME/rpcsym``, else
    ``~/.cache/rpcsym`` (the rule of ``generated/_native.py``)."""
    env = os.environ.get("RPCSYM_CACHE")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rpcsym"


def kernel_status(model: str) -> dict:
    """``{"kernel": "native"|"python", "kernel_reason": str|None, "native_cache": str|None}`` of one model
    (evaluates its derivatives once, at the nominal parameters, which builds the compiled kernel if needed)."""
    from rpcsym.model.catalog import derivatives_module
    from rpcsym.parameters.values import bo105

    mod = derivatives_module(model)
    if getattr(mod, "KERNEL", None) is None and hasattr(mod, "matrices_and_derivatives"):
        mod.matrices_and_derivatives(bo105().vector(mod.PARAMETERS))
    kernel = getattr(mod, "KERNEL", None) or "python"
    if kernel == "native":
        cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or "cc"
        return {"kernel": "native", "kernel_reason": f"compiled C ({Path(cc).name})",
                "native_cache": str(cache_folder())}
    reason = getattr(mod, "NATIVE_ERROR", None) or "this model has no compiled kernel"
    return {"kernel": "python", "kernel_reason": str(reason), "native_cache": None}


def kernel_line(status: dict) -> str:
    """``native (compiled C (cc), cache ~/.cache/rpcsym)`` or ``python (RuntimeError: disabled by RPCSYM_NATIVE)``."""
    if status["kernel"] == "native":
        home = str(Path.home())
        cache = status["native_cache"]
        cache = "~" + cache[len(home):] if cache.startswith(home) else cache
        return f"native ({status['kernel_reason']}, cache {cache}; RPCSYM_NATIVE=0 turns it off)"
    return f"python ({status['kernel_reason']})"
