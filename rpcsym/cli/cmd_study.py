"""``rpcsym study NAME|all``: the sensitivity studies of docs/model.md sec. 15 (stability map and Bode plot)."""
from __future__ import annotations

import argparse
import contextlib
import sys

from rpcsym.core.outputs import output_run
from rpcsym.cli.common import (add_json_argument, add_model_argument, add_params_arguments, model_and_params_from_args,
                               print_json)

NAME = "study"
HELP = "run a sensitivity study (or all): stability-map and Bode figure, JSON/CSV curves, summary"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``NAME|all [--out DIR] [--n N] [--set ...] [--params FILE.toml] [--model NAME] [--json] [--list]
    [--no-progress]``."""
    from rpcsym.studies.cases import DEFAULT_N_FREQ

    parser.add_argument("name", nargs="?", default=None, metavar="NAME",
                        help="study name, or 'all' (see --list)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="write study_<NAME>.png, <NAME>.json and CSV curves into DIR (created if needed)")
    parser.add_argument("--n", type=int, default=DEFAULT_N_FREQ, metavar="N",
                        help=f"frequency points of each map over 0.1-20 Hz (default {DEFAULT_N_FREQ})")
    parser.add_argument("--list", action="store_true", help="list the studies and exit")
    parser.add_argument("--no-progress", dest="progress", action="store_false",
                        help="no progress bar on stderr (shown for several studies on a terminal)")
    add_params_arguments(parser)
    add_model_argument(parser)
    add_json_argument(parser)


def run(args: argparse.Namespace) -> int:
    """Print the summary of each study (table, or ``--json``: summary rows per study); write files to ``--out``
    (locked for the run, with a manifest: :func:`rpcsym.core.outputs.output_run`)."""
    with contextlib.ExitStack() as stack:
        return _run(args, stack)


def _run(args: argparse.Namespace, stack: contextlib.ExitStack) -> int:
    from rpcsym import studies as st
    from rpcsym.core.limits import FREQ_POINTS_MAX, check_count

    if args.list:
        for s in st.STUDIES:
            print(f"{s.name:<18s} {s.section:<5s} {s.title}")
        return 0
    if args.name is None:
        raise ValueError(f"give a study name or 'all'; valid: {', '.join(st.study_names())}")
    names = st.study_names() if args.name == "all" else (st.get_study(args.name).name,)
    check_count("--n", args.n, 20, FREQ_POINTS_MAX)
    model, params = model_and_params_from_args(args)
    out = None
    if args.out is not None:
        from rpcsym.presentation.figures import use_agg
        from rpcsym.presentation.report import check_output_folder

        use_agg()
        out = check_output_folder(args.out)
        stack.enter_context(output_run(out, "--out", "rpcsym study", replace=False))
    collected = {}
    cache: dict = {}  # the nominal case of most studies is computed once
    from tqdm import tqdm

    # a bar on stderr for several studies (``study all``: about a minute); None: only on a terminal
    bar = tqdm(names, desc="rpcsym study", unit="study", file=sys.stderr, dynamic_ncols=True,
               disable=(None if args.progress and len(names) > 1 else True))
    for name in bar:
        bar.set_postfix_str(name)
        res = st.run_study(name, base=params, n=args.n, model=model, cache=cache)
        if out is not None:
            from rpcsym.presentation.figures import save

            save(res.plot(), out / f"study_{name}.png")
            res.to_json(out / f"{name}.json")
            res.write_csv(out)
        if args.json:
            collected[name] = res.summary()
        else:
            print(res.summary_table(style="plain"))
            print()
    if args.json:
        print_json(collected)
    if out is not None and not args.json:
        print(f"files written to {out}", file=sys.stderr)
    return 0
