"""Immutable parameter sets (``rpcsym.Params``) and the nominal BO105 (``rpcsym.bo105``)."""
from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from rpcsym.parameters.registry import MATRIX_PARAMETERS, NAMES, SPEC_BY_NAME, unknown_name_error, validate_value

__all__ = ["Params", "ParameterInfo", "bo105", "load_data_file", "read_toml"]


@dataclass(frozen=True)
class ParameterInfo:
    """Documentation of one parameter value in a data file."""

    name: str
    value: float
    unit: str
    meaning: str
    source: str
    status: str = "public"
    plausible: tuple[float, float] | None = None


class Params(Mapping[str, float]):
    """An immutable, validated set of model parameters.

    Every canonical name of docs/model.md sec. 8 (and the extra derivation parameters of
    :mod:`rpcsym.parameters`) is an attribute. Use :meth:`replace` to change values.

    Parameters
    ----------
    values : mapping
        A value for every registered parameter.
    info : mapping, optional
        Per-parameter documentation (unit, meaning, source), as read from a data file.

    Raises
    ------
    ValueError
        A missing or unknown name, a non-finite value or a value outside its physical range.

    Examples
    --------
    >>> p = bo105()
    >>> p.replace(nu_zeta=0.7).nu_zeta
    0.7
    """

    __slots__ = ("_values", "_info")

    def __init__(self, values: Mapping[str, Any], info: Mapping[str, ParameterInfo] | None = None):
        for name in values:
            if name not in SPEC_BY_NAME:
                raise unknown_name_error(name)
        missing = [n for n in NAMES if n not in values]
        if missing:
            raise ValueError(f"missing parameter(s): {', '.join(missing)}")
        checked = {n: validate_value(n, values[n]) for n in NAMES}
        object.__setattr__(self, "_values", checked)
        object.__setattr__(self, "_info", dict(info or {}))

    # --- Mapping protocol -------------------------------------------------------------------
    def __getitem__(self, name: str) -> float:
        try:
            return self._values[name]
        except KeyError:
            raise unknown_name_error(name) from None

    def __iter__(self) -> Iterator[str]:
        return iter(NAMES)

    def __len__(self) -> int:
        return len(NAMES)

    def __getattr__(self, name: str) -> float:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(str(unknown_name_error(name))) from None

    def __setattr__(self, name, value):
        raise AttributeError("Params is immutable; use .replace(**changes)")

    def __repr__(self) -> str:
        inner = ", ".join(f"{n}={self._values[n]:.6g}" for n in NAMES)
        return f"Params({inner})"

    def __eq__(self, other) -> bool:
        return isinstance(other, Params) and self._values == other._values

    def __hash__(self) -> int:
        return hash(tuple(self._values[n] for n in NAMES))

    def __reduce__(self):
        return (Params, (self._values, self._info))

    # --- API ------------------------------------------------------------------------------
    def replace(self, **changes: float) -> "Params":
        """Return a copy with some values changed (each validated)."""
        values = dict(self._values)
        for name, value in changes.items():
            if name not in SPEC_BY_NAME:
                raise unknown_name_error(name)
            values[name] = value
        return Params(values, self._info)

    def to_dict(self) -> dict[str, float]:
        """All values as a plain ``dict`` in canonical order."""
        return {n: self._values[n] for n in NAMES}

    def info(self, name: str) -> ParameterInfo:
        """Unit, meaning and source of one parameter."""
        spec = SPEC_BY_NAME.get(name)
        if spec is None:
            raise unknown_name_error(name)
        base = self._info.get(name)
        if base is None:
            return ParameterInfo(name, self._values[name], spec.unit, spec.meaning, "user value", "user")
        return ParameterInfo(name, self._values[name], spec.unit, spec.meaning, base.source, base.status,
                             base.plausible)

    def matrix_vector(self) -> np.ndarray:
        """The generated-code argument vector (order of :data:`rpcsym.parameters.registry.MATRIX_PARAMETERS`)."""
        return np.array([self._values[n] for n in MATRIX_PARAMETERS], dtype=float)

    def vector(self, names: Sequence[str]) -> np.ndarray:
        """Values of the parameters ``names``, in that order (e.g. a generated model's ``PARAMETERS``).

        Raises
        ------
        ValueError
            A name that is not a registered parameter (with the closest suggestion).
        """
        out = np.empty(len(names), dtype=float)
        for i, n in enumerate(names):
            if n not in self._values:
                raise unknown_name_error(n)
            out[i] = self._values[n]
        return out

    def to_toml(self, path: str | Path | None = None) -> str:
        """Write the parameter set as a TOML file that :meth:`from_toml` reads back to an equal set.

        Every parameter becomes an entry of ``[parameters]`` with ``value`` (``repr`` of the float: exact),
        ``source``, ``status`` and ``plausible`` where known; the unit and meaning are comments.

        Parameters
        ----------
        path : path, optional
            File to write; without it only the text is returned.

        Returns
        -------
        str
            The TOML text.
        """
        def quoted(text: str) -> str:
            return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'

        lines = ["# rpcsym parameter set (read with rpcsym.Params.from_toml or `rpcsym ... --params FILE`)",
                 "# values in the units of rpcsym.parameters.registry", "", "[parameters]"]
        for name in NAMES:
            info = self.info(name)
            value = self._values[name]
            fields = [f"value = {float(value)!r}", f"source = {quoted(info.source)}", f"status = {quoted(info.status)}"]
            if info.plausible:
                fields.append(f"plausible = [{float(info.plausible[0])!r}, {float(info.plausible[1])!r}]")
            lines.append(f"# {name}: {' '.join(str(info.meaning).split())} ({info.unit})")
            lines.append(f"{name} = {{ " + ", ".join(fields) + " }")
        text = "\n".join(lines) + "\n"
        if path is not None:
            _write_text_atomic(Path(path), text)
        return text

    @classmethod
    def from_toml(cls, path: str | Path, base: "Params | None" = None) -> "Params":
        """Read a parameter file.

        The file has a table ``[parameters]`` whose entries are either plain numbers or tables with at
        least ``value`` (and optionally ``source``, ``status``, ``plausible = [lo, hi]``). Names not given
        are taken from ``base`` (default: the nominal BO105), so a file may hold only the changes.

        Raises
        ------
        ValueError
            Unreadable file, malformed TOML, unknown name or invalid value.
        """
        path = Path(path)
        doc = read_toml(path)
        values, info = _parse_parameters(doc, str(path))
        if base is None and len(values) < len(NAMES):
            base = bo105()
        if base is not None:
            merged = base.to_dict()
            merged.update(values)
            merged_info = dict(base._info)
            merged_info.update(info)
            return cls(merged, merged_info)
        return cls(values, info)


_ENTRY_FIELDS = ("value", "source", "status", "plausible")


def _parse_parameters(doc: Mapping[str, Any], origin: str) -> tuple[dict, dict]:
    """Validate a ``[parameters]`` table: every message names ``origin`` (the file) and the field."""
    table = doc.get("parameters")
    if not isinstance(table, Mapping):
        raise ValueError(f"{origin}: expected a [parameters] table")
    values: dict[str, float] = {}
    info: dict[str, ParameterInfo] = {}
    for name, entry in table.items():
        where = f"{origin}: parameters.{name}"
        if name not in SPEC_BY_NAME:
            raise ValueError(f"{where}: {unknown_name_error(name)}")
        spec = SPEC_BY_NAME[name]
        source, status, plaus = origin, "user", None
        if isinstance(entry, Mapping):
            for k in entry:
                if k not in _ENTRY_FIELDS:
                    raise ValueError(f"{where}: unknown field {k!r} (allowed: {', '.join(_ENTRY_FIELDS)})")
            if "value" not in entry:
                raise ValueError(f"{where}: no 'value' (an entry is a number or a table with value, source, "
                                 f"status, plausible)")
            value = entry["value"]
            source = _text(f"{where}.source", entry.get("source", origin))
            status = _text(f"{where}.status", entry.get("status", "public"))
            if "plausible" in entry:
                plaus = _plausible(f"{where}.plausible", entry["plausible"], name)
            where = f"{where}.value"
        else:
            value = entry
        try:
            x = validate_value(name, value)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        if plaus is not None and not plaus[0] <= x <= plaus[1]:
            import warnings

            warnings.warn(f"{where}: value {x!r} is outside its plausible range [{plaus[0]!r}, {plaus[1]!r}] "
                          f"({spec.unit}); accepted", UserWarning, stacklevel=2)
        values[name] = x
        info[name] = ParameterInfo(name, x, spec.unit, spec.meaning, source, status, plaus)
    return values, info


def _text(where: str, value) -> str:
    if not isinstance(value, str):
        raise ValueError(f"{where}: value {value!r} must be a string")
    return value


def _plausible(where: str, value, name: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"{where}: value {value!r} must be a list of two numbers [low, high]")
    try:  # each bound is a valid value of the parameter itself
        lo, hi = (validate_value(name, v) for v in value)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    if not lo < hi:
        raise ValueError(f"{where}: low {lo!r} must be below high {hi!r}")
    return (lo, hi)


def read_toml(path: str | Path, what: str = "parameter file") -> dict:
    """Read a TOML file; every failure (missing, unreadable, not UTF-8, malformed) is a ``ValueError`` naming it."""
    import os
    import stat

    path = Path(path)
    try:  # a regular file only: a FIFO or a device is refused, never waited on
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise ValueError(f"cannot read {what} {str(path)!r}: not a regular file")
            with os.fdopen(os.dup(fd), "rb") as fh:
                text = fh.read(1 << 26).decode("utf-8")
        finally:
            os.close(fd)
    except OSError as exc:
        raise ValueError(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"malformed TOML in {str(path)!r}: {exc}") from None


def load_data_file(name: str) -> Params:
    """Load a complete parameter set shipped in ``rpcsym/data``."""
    text = resources.files("rpcsym.data").joinpath(name).read_text(encoding="utf-8")
    values, info = _parse_parameters(tomllib.loads(text), f"rpcsym/data/{name}")
    return Params(values, info)


_BO105: Params | None = None


def bo105() -> Params:
    """The nominal BO105 in hover at sea level (docs/model.md sec. 8), from ``rpcsym/data/bo105.toml``."""
    global _BO105
    if _BO105 is None:
        _BO105 = load_data_file("bo105.toml")
    return _BO105


def _write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a private temporary in the same folder, ``fsync``-ed and renamed over
    ``path`` (no link followed, never a truncated file). The same rule as ``rpcsym.core.outputs.write_atomic``,
    which this layer (below ``rpcsym.core``) cannot import."""
    import os
    import tempfile

    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(text.encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
