"""``rpcsym trim``: hover trim (coning, collective, inflow, profile drag) at the blade loading C_T/sigma."""
from __future__ import annotations

import argparse
from pathlib import Path

from rpcsym.cli.common import add_json_argument, add_params_arguments, params_from_args, print_json

NAME = "trim"
HELP = "hover trim by blade-element momentum theory: beta0, theta0 (0.75 R), inflow, profile drag"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``[--set NAME=VALUE ...] [--params FILE.toml] [--json] [--out FILE]``."""
    add_params_arguments(parser)
    add_json_argument(parser)
    parser.add_argument("--out", default=None, metavar="FILE.csv|.json|.png|.pdf|.svg",
                        help="also write the trim curves over C_T/sigma 0.04-0.10: .csv or .json the data "
                             "(angles in rad: beta0_rad, theta0_rad), .png, .pdf or .svg the figure")


def _sweep_columns(sweep: dict) -> dict:
    """The trim sweep with its angles named with their unit (``beta0_rad``, ``theta0_rad``)."""
    return {(f"{k}_rad" if k in ("beta0", "theta0") else k): v for k, v in sweep.items()}


def run(args: argparse.Namespace) -> int:
    """Table (or ``--json``: ``beta0_rad, beta0_deg, theta0_rad, theta0_deg, inflow, profile_drag, ct, ct_sigma``)
    at ``ct_sigma`` of the parameters."""
    from rpcsym.model.hover_trim import trim, trim_sweep

    from rpcsym.cli.outputs import out_kind

    kind = out_kind(args.out)
    params = params_from_args(args)
    result = trim(params)
    if args.out:
        out = Path(args.out)
        sweep = trim_sweep(params)
        try:
            if kind == "figure":
                from rpcsym.presentation.figures import save, trim_figure, use_agg

                use_agg()
                save(trim_figure(sweep, result), out)
            elif kind == "csv":
                from rpcsym.core.export import write_csv

                write_csv(out, _sweep_columns(sweep))
            else:
                from rpcsym.core.export import write_json

                write_json(_sweep_columns(sweep), out)
        except OSError as exc:
            raise ValueError(f"--out {args.out!r}: cannot write: {exc.strerror or exc}") from None
    if args.json:
        from rpcsym.cli.records import trim_record

        print_json(trim_record(result))
    else:
        print(result.table())
        if args.out:
            print(f"wrote {args.out}")
    return 0
