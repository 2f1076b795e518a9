"""Output files and folders: checked names, atomic writes, no fixed temporary names, a lock per output folder.

Rules (docs/DEVELOPING.md):

* an output *file* name must be non-empty, must not be an existing directory and its folder must exist
  (:func:`output_file`); an output *folder* name must be non-empty and must not be an existing file
  (:func:`output_folder`);
* a file is written to a temporary made by :func:`tempfile.mkstemp` in the same folder (created with ``O_EXCL``,
  so it never follows a link somebody else planted) and then moved over the target with :func:`os.replace`
  (atomic; an existing link at the target is replaced, not followed) -- :func:`write_atomic`;
* a run that writes into a folder over several steps (Monte-Carlo with ``--resume``) holds an exclusive lock on
  ``FOLDER/.rpcsym.lock`` (:func:`folder_lock`); a second run on the same folder is refused with one line. The
  lock is an ``flock`` on the open file: it is released when the process ends, also after a crash;
* a run that writes a whole folder (``study --out``, ``report``) runs inside :func:`output_run`: the folder lock,
  and at the end a manifest ``FOLDER/written.json`` of every file the run wrote (name, size, sha256). With
  ``replace`` (a report: the folder is one run's) the files an earlier run listed and this one did not write
  are removed when they are unchanged since (their digest), else listed as ``stale``; without it (``study``,
  which adds studies to a folder) the earlier entries are kept.

:func:`write_atomic` and :func:`open_atomic` ``fsync`` the data before the rename, so a killed run leaves either
the old file or the new one, never a truncated one.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import stat
import tempfile
from pathlib import Path
from typing import IO, Callable, Iterator, BinaryIO

__all__ = ["output_file", "output_folder", "write_atomic", "write_text_atomic", "open_atomic", "check_writable",
           "folder_lock", "output_run", "OutputRun", "record", "LOCK_NAME", "MANIFEST_NAME"]

#: Name of the lock file of an output folder.
LOCK_NAME = ".rpcsym.lock"
#: Name of the manifest of an output folder (:func:`output_run`).
MANIFEST_NAME = "written.json"


def output_file(path, option: str = "--out") -> Path:
    """``path`` as a :class:`~pathlib.Path` of a file that can be written, checked before any work.

    Raises
    ------
    ValueError
        Empty name, an existing directory, a folder that does not exist.
    """
    text = os.fspath(path) if path is not None else ""
    if not str(text).strip():
        raise ValueError(f"{option}: empty file name; give a file such as map.png")
    p = Path(text)
    if p.is_dir():
        raise ValueError(f"{option} {str(p)!r}: is a directory; give a file name such as {str(p / 'figure.png')!r}")
    parent = p.parent
    if not parent.is_dir():
        raise ValueError(f"{option} {str(p)!r}: folder {str(parent)!r} does not exist")
    return p


def output_folder(path, option: str = "--out", create: bool = True) -> Path:
    """``path`` as the :class:`~pathlib.Path` of an output folder (created if ``create``) that can be written.

    Raises
    ------
    ValueError
        Empty name, an existing non-directory, a folder that cannot be created or written to.
    """
    text = os.fspath(path) if path is not None else ""
    if not str(text).strip():
        raise ValueError(f"{option}: empty folder name; give a folder such as results")
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{option} {str(p)!r}: exists and is not a folder")
    if create:
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ValueError(f"{option} {str(p)!r} is not writable: cannot create the folder: "
                             f"{exc.strerror or exc}") from None
        check_writable(p, option)
    return p


def check_writable(folder: Path, option: str = "--out") -> None:
    """Create and remove a private temporary in ``folder`` (``O_EXCL``: no fixed name, no link followed)."""
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".rpcsym-write-test-")
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise ValueError(f"{option} {str(folder)!r}: the folder is not writable: {exc.strerror or exc}") from None


def write_atomic(path, write: Callable[[BinaryIO], None]) -> Path:
    """Write ``path`` atomically: ``write(fh)`` fills a private temporary in the same folder, which is
    ``fsync``-ed and then replaces ``path`` (a link at ``path`` is replaced, never followed). On any error the
    temporary is removed and ``path`` is untouched."""
    with _atomic(path, "wb") as fh:
        write(fh)
    return Path(path)


def write_text_atomic(path, text: str) -> Path:
    """:func:`write_atomic` for UTF-8 text."""
    return write_atomic(path, lambda fh: fh.write(text.encode("utf-8")))


def open_atomic(path, newline: str | None = "") -> "contextlib.AbstractContextManager[IO[str]]":
    """``with open_atomic(path) as fh:`` -- a UTF-8 text file (``newline=""`` for :mod:`csv`) that replaces
    ``path`` when the block ends without an error (as :func:`write_atomic`); on an error ``path`` is untouched."""
    return _atomic(path, "w", newline=newline)


@contextlib.contextmanager
def _atomic(path, mode: str, newline: str | None = None):
    p = Path(path)
    fd, tmp = tempfile.mkstemp(dir=p.parent if str(p.parent) else ".", prefix=f".{p.name}.", suffix=".tmp")
    try:
        text = {} if "b" in mode else {"encoding": "utf-8", "newline": newline}
        with os.fdopen(fd, mode, **text) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    record(p)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def folder_lock(folder, option: str = "--out") -> Iterator[Path]:
    """Hold an exclusive lock on ``folder/.rpcsym.lock`` for the duration of the block.

    Raises
    ------
    ValueError
        Another process holds the lock (one line), or the lock file is a link or cannot be opened.
    """
    import fcntl

    path = Path(folder) / LOCK_NAME
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as exc:
        raise ValueError(f"{option} {str(folder)!r}: cannot open the lock file {LOCK_NAME}: "
                         f"{exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise ValueError(f"{option} {str(folder)!r}: another rpcsym run is writing into this folder (lock "
                             f"{LOCK_NAME}); wait for it or choose another folder") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield path
    finally:
        os.close(fd)  # releases the lock


# --- runs that write a whole folder: lock + manifest --------------------------------------------------------
_RUNS: list["OutputRun"] = []


def record(path) -> None:
    """Tell the active :func:`output_run` of ``path``'s folder (if any) that this run writes ``path`` (called by
    the atomic writers; call it for a file written by another process, e.g. a figure worker)."""
    p = Path(path).absolute()
    for run in _RUNS:
        if p.parent == run.folder:
            run.written.setdefault(p.name, None)


class OutputRun:
    """The files one run writes into its folder (see :func:`output_run`).

    Attributes
    ----------
    folder : Path
    written : dict
        Names written by this run (in the order written).
    removed, stale : list of str
        After the run: the files of an earlier run removed, and those kept because they changed since.
    """

    def __init__(self, folder: Path, program: str, replace: bool):
        self.folder = Path(folder).absolute()
        self.program = program
        self.replace = bool(replace)
        self.written: dict[str, None] = {}
        self.removed: list[str] = []
        self.stale: list[str] = []

    def previous(self) -> dict[str, dict]:
        """The entries of the folder's manifest before this run (``{}`` if none or unreadable)."""
        try:
            fd = os.open(self.folder / MANIFEST_NAME, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0)
                         | getattr(os, "O_NONBLOCK", 0))
        except OSError:
            return {}
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                return {}
            with os.fdopen(fd, "rb", closefd=False) as fh:
                doc = json.loads(fh.read(1 << 24).decode("utf-8"))
            entries = doc.get("files", []) if isinstance(doc, dict) else []
            return {e["name"]: e for e in entries if isinstance(e, dict) and _plain_name(e.get("name"))}
        except (ValueError, OSError, RecursionError, TypeError, KeyError, AttributeError):
            return {}
        finally:
            os.close(fd)

    def finish(self) -> Path:
        """Write the manifest; remove (``replace``) or keep the earlier run's files this run did not write."""
        before = self.previous()
        entries = {}
        for name in self.written:
            entry = _describe(self.folder / name)
            if entry is not None:
                entries[name] = entry
        for name, old in before.items():
            if name in entries or name == MANIFEST_NAME:
                continue
            if not self.replace:
                entries[name] = old
                continue
            now = _describe(self.folder / name)
            if now is None:
                continue  # gone already
            if now.get("sha256") == old.get("sha256"):
                with contextlib.suppress(OSError):
                    os.unlink(self.folder / name)  # a link is removed itself, never its target
                    self.removed.append(name)
                    continue
            self.stale.append(name)
        doc = {"program": self.program, "files": list(entries.values()), "removed": self.removed,
               "stale": self.stale}
        with _atomic(self.folder / MANIFEST_NAME, "w") as fh:
            fh.write(json.dumps(doc, indent=1) + "\n")
        return self.folder / MANIFEST_NAME


def _plain_name(name) -> bool:
    return isinstance(name, str) and name not in ("", ".", "..") and "/" not in name and "\0" not in name


def _describe(path: Path) -> dict | None:
    """``{"name", "bytes", "sha256"}`` of a regular file (not followed if a link), else ``None``."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    except OSError:
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        h, size = hashlib.sha256(), 0
        while True:
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                break
            h.update(chunk)
            size += len(chunk)
        return {"name": path.name, "bytes": size, "sha256": h.hexdigest()}
    finally:
        os.close(fd)


@contextlib.contextmanager
def output_run(folder, option: str = "--out", program: str = "rpcsym", replace: bool = True) -> Iterator[OutputRun]:
    """Hold the folder's lock (:func:`folder_lock`) for one run and write its manifest when it ends without an
    error (module docstring). The files are recorded by the atomic writers and :func:`record`.

    Raises
    ------
    ValueError
        Another run holds the folder (one line).
    """
    with folder_lock(folder, option):
        run = OutputRun(Path(folder), program, replace)
        _RUNS.append(run)
        try:
            yield run
        finally:
            _RUNS.remove(run)
        run.finish()
