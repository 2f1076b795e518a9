"""The one numpy-to-JSON conversion of the runtime (CLI ``--json``, report files, Monte-Carlo summaries).

Rules: mappings -> objects (keys as ``str``), sequences and arrays -> lists, numpy scalars -> Python
scalars, non-finite floats -> ``null`` (strict JSON), complex numbers -> ``{"real": re, "imag": im}``;
objects with a ``to_dict()`` method are converted through it. Anything else is returned unchanged (so
``json.dumps`` raises ``TypeError`` on a type nobody planned for).
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["to_jsonable", "dumps", "write_json"]


def to_jsonable(obj: Any) -> Any:
    """``obj`` with every numpy type, tuple, complex and non-finite float replaced by plain JSON types."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (complex, np.complexfloating)):
        return {"real": to_jsonable(obj.real), "imag": to_jsonable(obj.imag)}
    if isinstance(obj, Path):
        return str(obj)
    to_dict = getattr(obj, "to_dict", None)
    if callable(to_dict):
        return to_jsonable(to_dict())
    return obj


def dumps(obj: Any, indent: int | None = 2, compact: bool = False) -> str:
    """Strict JSON text of ``obj`` (see :func:`to_jsonable`); ``compact``: no spaces, no indentation."""
    if compact:
        return json.dumps(to_jsonable(obj), separators=(",", ":"), allow_nan=False)
    return json.dumps(to_jsonable(obj), indent=indent, allow_nan=False)


def write_json(path: str | os.PathLike, obj: Any, indent: int | None = 2, compact: bool = False,
               atomic: bool = True) -> Path:
    """Write :func:`dumps` of ``obj`` (and a final newline) to ``path``; ``atomic``: through a private temporary
    in the same folder replaced into place (:func:`rpcsym.core.outputs.write_atomic`: no fixed temporary name, no
    link followed). Returns the path."""
    path = Path(path)
    text = dumps(obj, indent=indent, compact=compact) + "\n"
    if atomic:
        from rpcsym.core.outputs import write_text_atomic

        write_text_atomic(path, text)
    else:
        path.write_text(text, encoding="utf-8")
    return path
