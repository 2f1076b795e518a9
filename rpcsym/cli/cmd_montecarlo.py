"""``rpcsym montecarlo``: probability of instability over the (tau_Y, G_Y) plane for a population of cases.

Examples::

    rpcsym montecarlo --spec example --samples 100000 --out mc_bo105   # the spec shipped with rpcsym
    rpcsym montecarlo --spec examples/montecarlo_bo105.toml --samples 100000 --out mc_bo105 --resume
    rpcsym montecarlo --spec examples/montecarlo_bo105.toml --samples 1000000 --scheduler tcp://host:8786 --out mc

See :mod:`rpcsym.montecarlo` for the spec format and the outputs.
"""
from __future__ import annotations

import argparse
import math
import os

from rpcsym.cli.common import (add_json_argument, add_model_argument, check_model_arg, format_table, model_arg,
                               print_json)
from rpcsym.core.limits import CHUNK_SIZE_MAX, SAMPLES_MAX, check_count

NAME = "montecarlo"
HELP = "Monte-Carlo robustness: P(unstable) over (tau_Y, G_Y) and the minimum critical gain of a population"

#: Delays of the human table (s); the nearest delays of the spec's grid are shown.
TABLE_DELAYS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--spec FILE.toml --samples N [--out DIR] [--resume] [--seed S] [--workers N] [--scheduler ADDRESS]
    [--chunk-size N] [--model NAME] [--no-progress] [--json]``."""
    parser.add_argument("--spec", required=True, metavar="FILE.toml",
                        help="Monte-Carlo spec (distributions, grids); 'example' for the BO105 spec shipped with "
                             "rpcsym (rpcsym/data/montecarlo_bo105.toml)")
    parser.add_argument("--samples", required=True, type=int, metavar="N",
                        help=f"number of samples, 1-{SAMPLES_MAX}")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="directory for the manifest, one file per finished chunk, result.npz, summary.json "
                             "and the figures probability.png, min_gain.png")
    parser.add_argument("--resume", action="store_true", help="continue the run in --out (finished chunks are kept)")
    parser.add_argument("--seed", type=int, default=None, metavar="S", help="random seed (default: the spec's)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="local worker processes (default: the number of cores)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on a dask cluster, e.g. tcp://127.0.0.1:8786 or tls://host:8786. The cluster runs "
                             "code sent by this process and this process unpickles its results: use only a "
                             "cluster you trust (and TLS on a network you do not)")
    parser.add_argument("--tls-ca-file", dest="tls_ca_file", default=None, metavar="FILE",
                        help="TLS: CA certificate of the cluster (with --tls-cert, --tls-key; needs a tls:// address)")
    parser.add_argument("--tls-cert", dest="tls_cert", default=None, metavar="FILE", help="TLS: client certificate")
    parser.add_argument("--tls-key", dest="tls_key", default=None, metavar="FILE", help="TLS: client private key")
    parser.add_argument("--scheduler-timeout", dest="scheduler_timeout", type=float, default=10.0, metavar="S",
                        help="seconds to wait for the scheduler (default 10)")
    parser.add_argument("--chunk-size", dest="chunk_size", type=int, default=None, metavar="N",
                        help="samples per chunk (default: the spec's)")
    add_model_argument(parser, default=None,
                       help_default="the spec's model = \"...\" (default residualized)")
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    add_json_argument(parser)


def _security(args: argparse.Namespace):
    """A ``distributed.security.Security`` from ``--tls-*`` (``None`` without them)."""
    files = (args.tls_ca_file, args.tls_cert, args.tls_key)
    if not any(files):
        return None
    if not all(files):
        raise ValueError("--tls-ca-file, --tls-cert, --tls-key: give all three (or none)")
    if args.scheduler is None or not str(args.scheduler).startswith("tls://"):
        raise ValueError(f"--scheduler: TLS options need a tls:// address, got {args.scheduler!r}")
    for opt, f in zip(("--tls-ca-file", "--tls-cert", "--tls-key"), files):
        if not os.path.isfile(f):
            raise ValueError(f"{opt}: {f!r} is not a file")
    try:
        from distributed.security import Security
    except ImportError:
        raise ValueError("--scheduler: dask.distributed is not installed (pip install 'dask[distributed]')") from None
    return Security(tls_ca_file=args.tls_ca_file, tls_client_cert=args.tls_cert, tls_client_key=args.tls_key,
                    require_encryption=True)


def _probability_text(e: dict) -> str:
    """``p +- stderr``, or ``< upper bound`` where no sample was unstable (the standard error is then 0)."""
    if e["p"] == 0 and e.get("p_upper_95") is not None:
        return f"< {e['p_upper_95']:.3g} (95 % upper bound)"
    return f"{e['p']:.4g} +- {e['stderr']:.2g}"


def run(args: argparse.Namespace) -> int:
    """A summary table by default; ``--json`` prints :meth:`rpcsym.analysis.montecarlo.MonteCarloResult.summary` (plus
    ``"files"``)."""
    from rpcsym.analysis.montecarlo import load_spec, run_montecarlo

    from rpcsym.analysis.montecarlo import WORKERS_MAX

    check_count("--samples", args.samples, 1, SAMPLES_MAX)
    if args.workers is not None:
        check_count("--workers", args.workers, 1, WORKERS_MAX)
    if args.chunk_size is not None:
        check_count("--chunk-size", args.chunk_size, 1, CHUNK_SIZE_MAX)
    security = _security(args)
    if args.seed is not None and args.seed < 0:
        raise ValueError(f"--seed: value {args.seed!r} outside the allowed range [0, inf)")
    if args.resume and args.out is None:
        raise ValueError("--resume needs --out DIR (the directory of the interrupted run)")
    if not (math.isfinite(args.scheduler_timeout) and args.scheduler_timeout > 0):
        raise ValueError(f"--scheduler-timeout: value {args.scheduler_timeout!r} outside the allowed range "
                         f"(0, inf) (s)")
    spec = load_spec(args.spec)
    model = model_arg(args)
    if model is not None:
        spec = spec.replace(model=check_model_arg(model))
    res = run_montecarlo(spec, args.samples, out=args.out, seed=args.seed, chunk_size=args.chunk_size,
                         workers=args.workers, scheduler=args.scheduler, scheduler_timeout=args.scheduler_timeout,
                         resume=args.resume, progress=args.progress, security=security)
    files = res.plot(args.out) if args.out is not None else []
    summary = res.summary()
    if args.out is not None:
        files = [f"{args.out}/manifest.json", f"{args.out}/result.npz", f"{args.out}/summary.json"] + files
    if args.json:
        summary["files"] = files
        print_json(summary)
        return 0
    print(f"{res.samples} samples (seed {res.seed}): {res.valid} valid, {res.rejected} rejected (outside the "
          f"parameter ranges, or no finite result), {res.open_loop_unstable} open-loop unstable; {res.chunks_computed} of "
          f"{res.chunks_total} chunks computed in {res.elapsed_s:.1f} s")
    if res.valid == 0:
        print("no valid sample: every sample was rejected (see rpcsym params for the ranges); no statistics")
        for f in files:
            print(f"wrote {f}")
        return 0
    p_any = summary["p_unstable_any_delay_at_gain_1"]
    if p_any is not None:
        up = summary["p_unstable_any_delay_at_gain_1_upper_95"]
        print("P(unstable at G_Y = 1 for some delay) " + (f"< {up:.3g} (none of {res.valid} samples; one-sided 95 % "
                                                          f"upper bound)" if p_any == 0 else f"= {p_any:.4g}"))
    rows = []
    shown = set()
    for t in TABLE_DELAYS:
        j = min(range(len(res.delays_s)), key=lambda k: abs(res.delays_s[k] - t))
        if j in shown:
            continue
        shown.add(j)
        e = summary["p_unstable_at_gain_1"][j]
        rows.append((f"{1e3 * e['delay_s']:g}", _probability_text(e), f"{res.nominal_gain[j]:.4g}"))
    print(format_table(["tau_Y (ms)", "P(unstable at G_Y = 1)", "nominal G_crit (-)"], rows))
    print("(+- one standard error; '< x': no unstable sample, x the one-sided 95 % upper bound, Clopper-Pearson)")
    q = summary["min_gain_quantiles"]
    if q:
        print("minimum critical gain: " + ", ".join(f"{k} {v:.4g}" for k, v in q.items())
              + f"; nominal {res.nominal_min_gain:.4g}")
    for f in files:
        print(f"wrote {f}")
    return 0
