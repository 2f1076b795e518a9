"""``python -m derive [--check] [--serial] [--quiet] [--jobs N]``: derive every declared model, regenerate ``generated/``.

``--check`` regenerates into memory and exits 1 naming every stale or missing file (CI runs it). Both modes
leave the derived symbolic models in a cache keyed by the inputs hash (``derive.cache``), which the test suite
reuses instead of deriving them again.
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time

from . import cache
from . import models as declared
from .assemble import _LOADS_CACHE, build
from .blade import blade_loads
from .codegen import (ROOT, entries_header, entries_section, generate_derivatives, generate_index,
                      generate_matrices, generate_native)

PINNED_SYMPY = "1.14.0"


def _derive_loads(key):
    t0, c0 = time.perf_counter(), time.process_time()
    value = blade_loads(dict(key))
    return key, value, time.perf_counter() - t0, time.process_time() - c0


def _loads_label(key) -> str:
    return "loads " + (", ".join(f"{k}={v}" for k, v in key) or "default")


def critical_path(timings: dict, jobs: int) -> float:
    """CPU-time critical path of the two stages on ``jobs`` workers (longest-first list scheduling)."""
    total = 0.0
    for stage in ("loads", "models"):
        tasks = sorted((t["cpu"] for k, t in timings.items() if "cpu" in t and k.startswith("loads ") == (stage == "loads")),
                       reverse=True)
        workers = [0.0] * max(1, jobs)
        for x in tasks:
            workers[workers.index(min(workers))] += x
        total += max(workers)
    return total


def _render_model(name: str, verbose: bool):
    t0, c0 = time.perf_counter(), time.process_time()
    model = build(name)
    t1, c1 = time.perf_counter(), time.process_time()
    files = {f"generated/{name}.py": generate_matrices(model),
             f"generated/{name}_derivatives.py": generate_derivatives(model)}
    t2, c2 = time.perf_counter(), time.process_time()
    if verbose:
        print(f"  {name}: assembled in {t1 - t0:.1f} s, code generated in {t2 - t1:.1f} s "
              f"(CPU {c1 - c0:.1f} + {c2 - c1:.1f} s)", flush=True)
    model.per_blade = {}  # large intermediate expressions: not needed by the parent or the cache
    return name, files, entries_section(model), model, {"assemble": t1 - t0, "codegen": t2 - t1,
                                                        "cpu": c2 - c0}


def _pool(jobs: int):
    if jobs > 1 and "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork").Pool(jobs)
    return None


def derive_all(verbose: bool = True, jobs: int | None = None):
    """Derive every declared model: (files {relative path: text}, models {name: Model}, timings).

    The per-blade loads are derived once per distinct set of ``"loads"``-stage options, then every model is
    assembled and generated; both stages run in forked worker processes (``jobs``, default the number of
    CPUs) where the platform allows it. The output does not depend on how it was computed.
    """
    jobs = (os.cpu_count() or 1) if jobs is None else jobs
    names = [m.name for m in declared.MODELS]
    keys = sorted({declared.load_key(m.resolved()) for m in declared.MODELS})
    # longest task first (CPU times of the last run, if known): shortens the critical path of each stage;
    # the output does not depend on the order
    previous = cache.timings()
    keys.sort(key=lambda k: -previous.get(_loads_label(k), {}).get("cpu", 0.0))
    order = sorted(names, key=lambda n: -previous.get(n, {}).get("cpu", 0.0))
    timings: dict[str, dict[str, float]] = {}
    t0 = time.perf_counter()
    pool = _pool(min(jobs, len(keys)))
    loaded = pool.map(_derive_loads, keys) if pool else [_derive_loads(k) for k in keys]
    if pool:
        pool.close()
        pool.join()
    for key, value, dt, cpu in loaded:
        _LOADS_CACHE[key] = value
        timings[_loads_label(key)] = {"loads": dt, "cpu": cpu}
        if verbose:
            print(f"  blade loads ({', '.join(f'{k}={v}' for k, v in key) or 'default options'}) derived in "
                  f"{dt:.1f} s (CPU {cpu:.1f} s)", flush=True)
    t_loads = time.perf_counter() - t0
    pool = _pool(min(jobs, len(names)))
    args = [(n, verbose) for n in order]
    if pool:
        results = pool.starmap(_render_model, args, chunksize=1)
        pool.close()
        pool.join()
    else:
        results = [_render_model(*a) for a in args]
    files: dict[str, str] = {}
    models = {}
    lines = entries_header()
    for name, mfiles, section, model, tm in sorted(results, key=lambda r: names.index(r[0])):
        files.update(mfiles)
        lines += section
        models[name] = model
        timings[name] = tm
    files["generated/entries.md"] = "\n".join(lines) + "\n"
    files["generated/_native.py"] = generate_native()
    files["generated/models.py"] = generate_index([models[n] for n in names], declared.DEFAULT)
    timings["total"] = {"loads stage": t_loads, "wall": time.perf_counter() - t0}
    return files, models, timings


def render_all(verbose: bool = True, parallel: bool = True) -> dict[str, str]:
    """Every generated file: relative path -> text."""
    return derive_all(verbose, None if parallel else 1)[0]


def main(argv=None) -> int:
    import sympy

    parser = argparse.ArgumentParser(prog="python -m derive", description=__doc__)
    parser.add_argument("--check", action="store_true", help="exit 1 if generated/ is stale")
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("--serial", action="store_true", help="derive in this process only")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default: CPU count)")
    args = parser.parse_args(argv)
    if sympy.__version__ != PINNED_SYMPY:
        print(f"derive: sympy {PINNED_SYMPY} is pinned for regeneration, found {sympy.__version__}",
              file=sys.stderr)
        return 2
    if args.jobs is not None and args.jobs < 1:
        print(f"derive: --jobs must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    files, models, timings = derive_all(verbose=not args.quiet, jobs=1 if args.serial else args.jobs)
    cache.store(models, dict(_LOADS_CACHE), timings)
    if not args.quiet:
        cpu = sum(t.get("cpu", 0.0) for t in timings.values())
        print(f"derive: CPU {cpu:.1f} s in the workers; critical path on 2 idle cores {critical_path(timings, 2):.1f} s "
              f"(+ start-up); wall {timings['total']['wall']:.1f} s")
    stale = []
    for rel, text in files.items():
        path = ROOT / rel
        current = path.read_text(encoding="utf-8") if path.exists() else None
        if current != text:
            stale.append(rel)
            if not args.check:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text, encoding="utf-8")
    orphans = sorted(f"generated/{p.name}" for p in (ROOT / "generated").glob("*.py")
                     if p.name != "__init__.py" and f"generated/{p.name}" not in files)
    dt = time.perf_counter() - t0
    if args.check and orphans:
        for rel in orphans:
            print(f"derive --check: {rel} belongs to no declared model (delete it)", file=sys.stderr)
        return 1
    for rel in orphans:
        print(f"derive: note: {rel} belongs to no declared model; delete it", file=sys.stderr)
    if args.check:
        if stale:
            for rel in stale:
                print(f"derive --check: stale generated file: {rel} (run `python -m derive`)", file=sys.stderr)
            return 1
        print(f"derive --check: generated/ is up to date ({len(files)} files, {dt:.1f} s)")
        return 0
    print(f"derive: wrote {len(stale)} of {len(files)} files in {dt:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
