"""Results to files: JSON (through the one encoder, :mod:`rpcsym.core.jsonio`) and CSV writers and readers.

``to_dict()`` methods of the result classes return :func:`plain` values (floats, lists, dicts; ``None``
for a non-finite float); :func:`write_json` and :func:`write_csv` put them into files, :func:`read_csv`
reads a written CSV back into columns.
"""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from rpcsym.core.outputs import write_text_atomic
from rpcsym.core.jsonio import dumps as jsonio_dumps, to_jsonable, write_json as jsonio_write_json

__all__ = ["plain", "dumps", "write_json", "read_json", "write_csv", "read_csv", "read_bytes", "READ_MAX_BYTES",
           "column", "checked_array"]

#: Largest file the readers read (bytes): the results of the ceilings are far smaller.
READ_MAX_BYTES = 1 << 30


def plain(obj: Any) -> Any:
    """numpy scalars and arrays, tuples, mappings and complex numbers as plain JSON types: the one conversion
    of the runtime, :func:`rpcsym.core.jsonio.to_jsonable` (non-finite floats ``None``, complex
    ``{"real", "imag"}``)."""
    return to_jsonable(obj)


def dumps(obj: Any, indent: int | None = 1) -> str:
    """Strict JSON text of :func:`plain` ``(obj)`` (:func:`rpcsym.core.jsonio.dumps`)."""
    return jsonio_dumps(obj, indent=indent)


def write_json(obj: Any, path: str | Path) -> Path:
    """Write ``obj`` as strict JSON to ``path`` (:func:`rpcsym.core.jsonio.write_json`)."""
    return jsonio_write_json(path, obj, indent=1, atomic=True)


def read_bytes(path: str | Path, limit: int | None = None) -> bytes:
    """The bytes of the regular file ``path`` (a FIFO, a device or a folder is refused, never waited on).

    Raises
    ------
    ValueError
        Not a regular file, larger than ``limit`` (default :data:`READ_MAX_BYTES`), unreadable (one line).
    """
    import os
    import stat

    limit = READ_MAX_BYTES if limit is None else int(limit)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"{path}: not a regular file")
        if st.st_size > limit:
            raise ValueError(f"{path}: {st.st_size} bytes; larger than the {limit} bytes a result file can have")
        chunks, size = [], 0
        while True:
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                return b"".join(chunks)
            size += len(chunk)
            if size > limit:
                raise ValueError(f"{path}: larger than the {limit} bytes a result file can have")
            chunks.append(chunk)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def read_json(path: str | Path, kind: type | None = dict) -> Any:
    """Read a JSON file (UTF-8, a byte-order mark allowed) whose top level is a ``kind`` (default an object).

    Raises
    ------
    ValueError
        Not a regular file, not UTF-8, not JSON, nested too deeply, a top level of another type (one line).
    """
    data = read_bytes(path)
    try:
        obj = json.loads(data.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a UTF-8 text file") from None
    except RecursionError:
        raise ValueError(f"{path}: JSON nested too deeply") from None
    except ValueError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    if kind is not None and not isinstance(obj, kind):
        raise ValueError(f"{path}: expected a JSON {'object' if kind is dict else kind.__name__}, got "
                         f"{type(obj).__name__}")
    return obj


def checked_array(where: str, name: str, value, ndim: int | None = 1, allow_none: bool = False) -> np.ndarray:
    """``value`` (a list of numbers; ``None`` entries ``nan`` with ``allow_none``) as a float array of ``ndim``
    dimensions, else ``ValueError`` naming ``where`` and ``name``."""
    if isinstance(value, (str, bytes, bool, dict)) or value is None:
        raise ValueError(f"{where}: {name} must be an array of numbers, got {type(value).__name__}")
    try:
        a = np.array(value, dtype=object)
        if allow_none:
            a = np.where(np.equal(a, None), np.nan, a)
        if any(isinstance(v, (bool, str, bytes)) for v in a.reshape(-1)):
            raise TypeError
        a = a.astype(float)
    except (TypeError, ValueError, OverflowError, RecursionError):
        raise ValueError(f"{where}: {name} must be an array of numbers") from None
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"{where}: {name} must have {ndim} dimension(s), got shape {a.shape}")
    return a


def column(where: str, cols: Mapping[str, np.ndarray], name: str) -> np.ndarray:
    """Column ``name`` of :func:`read_csv`'s result, or ``ValueError`` naming the file and the column."""
    if name not in cols:
        raise ValueError(f"{where}: no column {name!r} (found: {', '.join(cols) or 'none'})")
    return cols[name]


def write_csv(path: str | Path, columns: Mapping[str, Sequence[float]], digits: int | None = None) -> Path:
    """Write equally long columns (header = the keys; floats as the shortest text that reads back exactly,
    or with ``digits`` significant digits; ``nan``/``inf`` as such).

    Raises
    ------
    ValueError
        Columns of different lengths.
    """
    names = list(columns)
    data = [np.asarray(columns[n]).reshape(-1) for n in names]
    lengths = {a.size for a in data}
    if len(lengths) > 1:
        raise ValueError(f"columns: lengths differ ({', '.join(f'{n} {a.size}' for n, a in zip(names, data))})")
    path = Path(path)
    fh = io.StringIO(newline="")
    w = csv.writer(fh)
    w.writerow(names)
    for row in zip(*data):
        w.writerow([(repr(float(v)) if digits is None else format(float(v), f".{digits}g"))
                    if isinstance(v, (float, np.floating)) else v for v in row])
    write_text_atomic(path, fh.getvalue())  # a private temporary replaced into place (rpcsym.core.outputs)
    return path


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a CSV file written by :func:`write_csv`, as float arrays.

    Raises
    ------
    ValueError
        Not a regular UTF-8 file (a byte-order mark is allowed), no header or an empty or repeated column name,
        a row of another length than the header (ragged or truncated), a field that is not a number (one line
        naming the file, the row and the column).
    """
    data = read_bytes(path)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a UTF-8 text file") from None
    try:
        rows = [r for r in csv.reader(io.StringIO(text, newline=""))]
    except csv.Error as exc:
        raise ValueError(f"{path}: not a CSV file ({exc})") from None
    if not rows or not rows[0]:
        raise ValueError(f"{path}: empty CSV file (no header)")
    head, body = [h.strip() for h in rows[0]], rows[1:]
    if any(not h for h in head) or len(set(head)) != len(head):
        raise ValueError(f"{path}: empty or repeated column names in the header")
    out = np.empty((len(body), len(head)))
    for k, r in enumerate(body, start=2):
        if len(r) != len(head):
            raise ValueError(f"{path}: row {k} has {len(r)} fields, the header {len(head)} (a ragged or cut file)")
        for i, v in enumerate(r):
            try:
                out[k - 2, i] = float(v)
            except ValueError:
                raise ValueError(f"{path}: row {k}, column {head[i]!r}: {v[:40]!r} is not a number") from None
    return {h: out[:, i].copy() for i, h in enumerate(head)}
