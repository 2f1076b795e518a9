"""``rpcsym modes``: eigenvalues of the 6-DOF vehicle with frequency, damping and physical names."""
from __future__ import annotations

import argparse

from rpcsym.cli.common import add_json_argument, add_vehicle_arguments, vehicle_from_args
from rpcsym.cli.outputs import add_out_argument, out_kind
from rpcsym.cli.records import emit_data, mode_records
from rpcsym.model.catalog import model_info

NAME = "modes"
HELP = "eigenvalues of the vehicle (--model NAME): named modes with frequency (Hz) and damping"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``[--set NAME=VALUE ...] [--params FILE.toml] [--model NAME] [--out FILE.csv|.json] [--json]``."""
    add_vehicle_arguments(parser)
    add_out_argument(parser, "the modes (one row per mode)", figure=False)
    add_json_argument(parser)


def unstable_modes_warning(records) -> str | None:
    """The one warning line for a vehicle with modes in the right half-plane (``None`` when there is none)."""
    bad = [r for r in records if r["real_rad_s"] > 1e-9]
    if not bad:
        return None
    names = ", ".join(f"{r['name']} ({r['real_rad_s']:+.3g} rad/s)" for r in bad)
    return f"warning: the vehicle is unstable on its own (open loop): {names}"


def run(args: argparse.Namespace) -> int:
    """Human table by default; ``--json`` (and ``--out FILE.json``) prints ``{"model", "modes": [{"name",
    "label", "kind", "real_rad_s", "imag_rad_s", "freq_hz", "damping_ratio", "content", "participation"},
    ...]}`` (``name``: what the mode is, by its largest content; ``label``: the paper's name of the root in
    Tables 2/3 or ``null``; ``content`` the energy share of each group), in the order of
    :data:`rpcsym.model.modes.MODE_NAMES`; ``--out FILE.csv`` one row per mode."""
    import sys

    kind = out_kind(args.out, figure=False)
    vehicle = vehicle_from_args(args)
    modes = vehicle.modes()
    records = mode_records(modes.to_dict())
    warning = unstable_modes_warning(records)
    if warning:
        sys.stderr.write(f"rpcsym modes: {warning}\n")
    if emit_data(args, kind, {"model": vehicle.model, "modes": records}, records):
        return 0
    info = model_info(vehicle.model)
    print(f"{vehicle!r}: {info.description}")
    print(modes.table())
    return 0
