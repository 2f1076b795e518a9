"""``rpcsym design``: the smallest design change that buys a required PAO margin (see :func:`rpcsym.design`)."""
from __future__ import annotations

import argparse
import math

from rpcsym.cli.common import add_json_argument, add_vehicle_arguments, format_table, print_json, vehicle_from_args
from rpcsym.cli.loop_options import add_frequency_arguments, check_frequency_args
from rpcsym.cli.main import UsageError

NAME = "design"
HELP = "the smallest change of chosen parameters that gives G_crit >= G_target over a delay window for every pilot"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--var NAME=LO:HI ... [--target G] [--pilot N ...] [--tau-max S] [--tau-min S] [--weight NAME=W ...]
    [--minimise NAME | --maximise NAME] [--start NAME=V ...] [--max-iter K] [--quiet] [--set ...] [--model NAME]
    [--out FILE.json|.csv|.png|.pdf|.svg] [--json]``."""
    parser.add_argument("--var", dest="variables", action="append", default=None, metavar="NAME=LO:HI",
                        help="a design variable and its bounds (repeatable; default lag_damping=0:0.05), e.g. "
                             "--var k_pzeta=-0.3:0")
    parser.add_argument("--target", type=float, default=2.0, metavar="G",
                        help="required critical gain G_target at every delay of the window (default 2)")
    parser.add_argument("--pilot", dest="pilots", type=int, action="append", default=None, metavar="N",
                        help="pilot of Table 1 to constrain (repeatable; default 1, 2 and 3)")
    parser.add_argument("--tau-max", dest="tau_max", type=float, default=None, metavar="S",
                        help="end of the delay window (s, default 0.6)")
    parser.add_argument("--tau-min", dest="tau_min", type=float, default=0.0, metavar="S",
                        help="start of the delay window (s, default 0)")
    parser.add_argument("--weight", dest="weights", action="append", default=[], metavar="NAME=W",
                        help="weight of a variable's change in the objective (repeatable; default 1; each change "
                             "counts as a fraction of its bound range)")
    goal = parser.add_mutually_exclusive_group()
    goal.add_argument("--minimise", "--minimize", dest="minimise", default=None, metavar="NAME",
                      help="minimise this variable instead of the weighted change (e.g. the lag damper)")
    goal.add_argument("--maximise", "--maximize", dest="maximise", default=None, metavar="NAME",
                      help="maximise this variable instead of the weighted change")
    parser.add_argument("--start", dest="start", action="append", default=[], metavar="NAME=V",
                        help="starting value of a variable (repeatable; default its nominal value)")
    parser.add_argument("--p-max", dest="p_max", type=float, default=None, metavar="P",
                        help="also keep the (smoothed) probability that a pilot of the Table 1 population is unstable "
                             "at G_Y = 1 on the window at most P (common random numbers; docs/design.md)")
    parser.add_argument("--samples", type=int, default=100, metavar="N",
                        help="pilots of the population of --p-max (default 100)")
    parser.add_argument("--seed", type=int, default=2026, metavar="S", help="seed of the population (default 2026)")
    parser.add_argument("--max-iter", dest="max_iter", type=int, default=60, metavar="K",
                        help="optimiser iterations at most (default 60)")
    parser.add_argument("--quiet", action="store_true", help="no progress line per iteration on stderr")
    add_vehicle_arguments(parser)
    add_frequency_arguments(parser, f_min_hz=None)
    parser.add_argument("--out", default=None, metavar="FILE.json|.csv|.png|.pdf|.svg",
                        help="write the result: .json everything, .csv the iteration history, .png/.pdf/.svg the "
                             "figure (maps before and after, path of the design)")
    add_json_argument(parser)


def _pairs(items, option: str, shape: str = "NAME=VALUE") -> list[tuple[str, str]]:
    out = []
    for item in items or ():
        name, s, text = str(item).partition("=")
        if not s or not name.strip() or not text.strip():
            raise UsageError(f"{option} {item!r}: expected {shape}")
        out.append((name.strip(), text.strip()))
    return out


def _number(option: str, item: str, text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise UsageError(f"{option} {item!r}: {text!r} is not a number") from None
    if not math.isfinite(x):
        raise UsageError(f"{option} {item!r}: {text!r} is not finite")
    return x


def variables_from_args(items) -> dict[str, tuple[float, float]]:
    """``["lag_damping=0:0.05", ...]`` -> ``{"lag_damping": (0.0, 0.05)}`` (``UsageError`` on a malformed item)."""
    out: dict[str, tuple[float, float]] = {}
    for name, text in _pairs(items or ["lag_damping=0:0.05"], "--var", "NAME=LO:HI"):
        lo, s, hi = text.partition(":")
        item = f"{name}={text}"
        if not s:
            raise UsageError(f"--var {item!r}: expected NAME=LO:HI, e.g. --var lag_damping=0:0.05")
        if name in out:
            raise UsageError(f"--var {name}: given twice")
        out[name] = (_number("--var", item, lo), _number("--var", item, hi))
    return out


def _values(items, option: str) -> dict[str, float]:
    return {n: _number(option, f"{n}={t}", t) for n, t in _pairs(items, option)}


def _fmt(x, spec=".4g") -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def run(args: argparse.Namespace) -> int:
    """Tables by default; ``--json`` prints :meth:`rpcsym.analysis.design.DesignResult.to_dict`. A target that the
    bounds cannot reach is one line on stderr (the best margin reachable), exit status 2."""
    import sys

    from rpcsym.analysis.design import design
    from rpcsym.analysis.stability import DEFAULT_DELAY_RANGE_S
    from rpcsym.cli.outputs import out_kind

    kind = out_kind(args.out)
    check_frequency_args(args)
    variables = variables_from_args(args.variables)
    objective = (f"min:{args.minimise}" if args.minimise else f"max:{args.maximise}" if args.maximise else "change")
    tau_max = DEFAULT_DELAY_RANGE_S if args.tau_max is None else args.tau_max
    vehicle = vehicle_from_args(args)
    r = design(vehicle, variables, target=args.target, pilots=tuple(args.pilots or (1, 2, 3)),
               delay_range=(args.tau_min, tau_max), objective=objective, weights=_values(args.weights, "--weight"),
               start=_values(args.start, "--start"), f_min_hz=args.f_min_hz, f_max_hz=args.f_max_hz, n=args.n,
               max_iter=args.max_iter, progress=not args.quiet,
               population=None if args.p_max is None else {"p_max": args.p_max, "samples": args.samples,
                                                           "seed": args.seed})
    if not r.feasible:
        raise UsageError(r.message)
    if kind == "json":
        r.to_json(args.out)
    elif kind == "csv":
        r.to_csv(args.out)
    elif kind == "figure":
        from rpcsym.core.plotting import save_figure, use_agg

        use_agg()
        save_figure(r.plot(), args.out, dpi=120, bbox_inches="tight")
    if args.json:
        d = r.to_dict()
        if args.out:
            d["out"] = str(args.out)
        print_json(d)
        return 0
    print(r.message)
    if not r.success:
        sys.stderr.write("rpcsym design: warning: the optimiser did not converge; the design is feasible but may "
                         "not be the smallest\n")
    print(format_table(["variable", "unit", "lower", "upper", "nominal", "design", "change", "bound multiplier"],
                       [(n, r.units[n], f"{r.bounds[n][0]:.6g}", f"{r.bounds[n][1]:.6g}", f"{r.nominal[n]:.6g}",
                         f"{r.design[n]:.6g}", f"{r.change[n]:+.6g}", _fmt(r.bound_multipliers[n]))
                        for n in r.variables]))
    print()
    print(format_table(["pilot", "G_min before", "at (ms)", "at (Hz)", "G_min after", "at (ms)", "at (Hz)", "set by"],
                       [(str(p), _fmt(b["gain"]), _fmt(1e3 * b["delay_s"], ".0f"), _fmt(b["freq_hz"]),
                         _fmt(a["gain"]), _fmt(1e3 * a["delay_s"], ".0f"), _fmt(a["freq_hz"]), a["kind"])
                        for p, b, a in ((p, r.margins_before[p], r.margins_after[p]) for p in r.pilots)]))
    print()
    if r.population is not None:
        q = r.population
        print(f"P(a pilot of the population is unstable at G_Y = {q['gain']:g}) on the window, {q['samples']} pilots "
              f"(seed {q['seed']}): smoothed {q['p_before']:.4g} -> {q['p_after']:.4g} (at most {q['p_max']:g}), "
              f"sample fraction {q['fraction_before']:.4g} -> {q['fraction_after']:.4g}"
              + (f"; active, multiplier {q['multiplier']:.4g} per unit of p_max" if q["active"] else ""))
        print()
    if r.active:
        print("active constraints (multiplier: objective per unit of G_target; dG/dx: margin per unit of each "
              "variable):")
        print(format_table(["pilot", "local minimum", "delay (ms)", "freq (Hz)", "G", "multiplier",
                            *(f"dG/d{n}" for n in r.variables)],
                           [(str(c["pilot"]), c["kind"], f"{1e3 * c['delay_s']:.0f}", f"{c['freq_hz']:.4g}",
                             f"{c['gain']:.6g}", f"{c['multiplier']:.4g}", *(f"{c['d_gain'][n]:+.4g}" for n in r.variables))
                            for c in r.active]))
    elif r.population is not None and r.population["active"]:
        print("the population constraint is the only active one")
    else:
        print("no active constraint: the starting design already meets the target (nothing to change)")
    print(f"{r.iterations} iterations, {r.evaluations} design evaluations (the boundary of {len(r.pilots)} "
          f"pilot{'s' if len(r.pilots) > 1 else ''} each)")
    if args.out:
        print(f"wrote {args.out}")
    return 0
