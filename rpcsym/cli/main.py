"""The ``rpcsym`` command: sub-commands are the modules ``rpcsym/cli/cmd_*.py``.

Each such module defines ``NAME`` (the sub-command), ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``. Errors meant for the user are raised as :class:`UsageError` (or ``ValueError``) and
printed as one line on stderr with exit status 2, without a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
import warnings

import rpcsym.cli as _pkg

#: exit status after the reader of stdout went away (``rpcsym params | head -1``): 128 + SIGPIPE
EXIT_BROKEN_PIPE = 141


class UsageError(Exception):
    """A user error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage dump; the sub-command's name kept ("rpcsym roots")
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _commands():
    mods = []
    for info in sorted(pkgutil.iter_modules(_pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("cmd_"):
            mods.append(importlib.import_module(f"rpcsym.cli.{info.name}"))
    return mods


def _version() -> str:
    from rpcsym import __version__

    return __version__


def _quiet_broken_pipe() -> int:
    """The reader closed the pipe: drop what is left of stdout silently (no traceback, no message)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return EXIT_BROKEN_PIPE


#: The ceilings (rpcsym.core.limits) that apply to each command's options; ``rpcsym --help`` lists all of them once.
COMMAND_CEILINGS = {
    "margin": ("delays", "frequencies"), "map": ("delays", "frequencies", "branches"), "bode": ("frequencies",),
    "nyquist": ("gains", "delays", "frequencies"), "roots": ("gains", "delays", "roots"),
    "simulate": ("gains", "delays", "steps"), "gradient": ("delays", "frequencies"), "study": ("frequencies",),
    "montecarlo": ("samples",),
}


def ceilings_text(keys=None) -> str:
    """The ceilings of :mod:`rpcsym.core.limits` in one paragraph: all of them (``keys=None``) or those named."""
    from rpcsym.core import limits as L
    from rpcsym.core.limits import help_text

    if keys is None:
        return help_text()
    parts = {"delays": f"delays 0-{L.DELAY_MAX_S:g} s (at most {L.DELAY_POINTS_MAX})",
             "gains": f"gains 0-{L.GAIN_MAX:g}",
             "frequencies": f"frequencies {L.F_MIN_HZ:g}-{L.F_MAX_HZ:g} Hz with at most {L.FREQ_POINTS_MAX} points",
             "roots": f"{L.ROOTS_MAX} roots, Chebyshev order {L.ORDER_MAX}",
             "branches": f"{L.BRANCH_POINTS_MAX} drawn map-branch points (about tau_max x f_max x n)",
             "steps": f"{L.SIMULATION_STEPS_MAX} simulation steps over at most {L.T_END_MAX_S:g} s",
             "samples": f"{L.SAMPLES_MAX} Monte-Carlo samples in chunks of at most {L.CHUNK_SIZE_MAX}"}
    return ("Ceilings (refused with one line, exit 2, before any work): " + ", ".join(parts[k] for k in keys)
            + " (all of them: rpcsym --help).")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="rpcsym", description="Rotorcraft-pilot coupling stability analysis (BO105 roll/lateral PAO).",
                     epilog=ceilings_text())
    parser.add_argument("--version", action="version", version=f"rpcsym {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for mod in _commands():
        keys = COMMAND_CEILINGS.get(mod.NAME)
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP,
                           epilog=ceilings_text(keys) if keys else None)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv == ["--version"]:  # fast path: no sub-command is imported
        print(f"rpcsym {_version()}")
        return 0
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    caught: list = []
    try:
        # warnings (numpy's included) are held back: after an error only the one-line message is printed;
        # after success they are shown as usual
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            status = int(args._run(args) or 0)
        for w in caught:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
        sys.stdout.flush()
        return status
    except BrokenPipeError:
        return _quiet_broken_pipe()
    except (UsageError, ValueError, OSError) as exc:
        sys.stderr.write(f"rpcsym {args.command}: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("rpcsym: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
