"""``python -m derive [--check | --check-fast] [--model NAME ...] [--serial] [--quiet] [--jobs N]``: derive the
declared models, regenerate ``generated/``.

``python -m derive`` derives every model and writes ``generated/``; ``--model NAME`` derives that model only and
writes its two files and its parts of ``entries.md`` and ``models.py`` (the physics changed for one model: wait
for one). ``--check`` regenerates into memory and exits 1 naming every stale or missing file (every model; with
``--model``, that model's files). ``--check-fast`` (the README's test command) proves freshness cheaply: every
generated file records the hash of the derivation sources it was made from (line 2: ``sympy V; inputs sha256
H``), which must be the hash of the current ``derive/*.py``, templates and parameter registry; the index must
list the declared models with their options; and one model (``rigid``; ``--model`` another) is regenerated for
real and compared byte for byte. After changing ``derive/`` run ``python -m derive`` and the full ``--check``
(``.ci/run`` does). Every mode leaves the models it derived in a cache keyed by the inputs hash
(``derive.cache``), which the test suite reuses instead of deriving them again.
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
from .codegen import (ROOT, entries_header, entries_section, generate_derivatives, generate_matrices,
                      generate_native, index_entry, inputs_hash, read_index, recorded_provenance, render_index,
                      split_entries)

PINNED_SYMPY = "1.14.0"
#: the model ``--check-fast`` regenerates for real (the cheapest of the declared models)
FAST_CHECK_MODEL = "rigid"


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


def derive_models(names, verbose: bool = True, jobs: int | None = None):
    """Derive the declared models ``names``: (files ``{name: {relative path: text}}``, entries.md sections
    ``{name: lines}``, models ``{name: Model}``, timings).

    The per-blade loads are derived once per distinct set of ``"loads"``-stage options among ``names`` (those
    already in :data:`derive.assemble._LOADS_CACHE` are reused), then every model is assembled and generated;
    both stages run in forked worker processes (``jobs``, default the number of CPUs) where the platform
    allows it. The output does not depend on how it was computed.
    """
    jobs = (os.cpu_count() or 1) if jobs is None else jobs
    names = [declared.get(n).name for n in names]
    keys = sorted({declared.load_key(declared.get(n).resolved()) for n in names} - set(_LOADS_CACHE))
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
    files, sections, models = {}, {}, {}
    for name, mfiles, section, model, tm in sorted(results, key=lambda r: names.index(r[0])):
        files[name], sections[name], models[name], timings[name] = mfiles, section, model, tm
    timings["total"] = {"loads stage": t_loads, "wall": time.perf_counter() - t0}
    return files, sections, models, timings


def derive_all(verbose: bool = True, jobs: int | None = None):
    """Derive every declared model: (files {relative path: text}, models {name: Model}, timings)."""
    names = [m.name for m in declared.MODELS]
    per_model, sections, models, timings = derive_models(names, verbose, jobs)
    files = {rel: text for n in names for rel, text in per_model[n].items()}
    files.update(shared_files(sections, {n: index_entry(models[n]) for n in names}))
    return files, models, timings


def shared_files(sections: dict, entries: dict, header: list[str] | None = None,
                 provenance: str | None = None) -> dict[str, str]:
    """``generated/entries.md``, ``_native.py`` and ``models.py`` from every model's entries.md section and index
    entry (declaration order). ``header`` (the opening lines of entries.md) and ``provenance`` (line 2 of
    models.py) replace the current ones where given (:func:`splice`)."""
    lines = list(entries_header() if header is None else header)
    for name in sections:
        lines += sections[name]
    index = render_index(entries, declared.DEFAULT)
    if provenance is not None:
        index_lines = index.split("\n")
        index_lines[1] = provenance
        index = "\n".join(index_lines)
    return {"generated/entries.md": "\n".join(lines) + "\n", "generated/_native.py": generate_native(),
            "generated/models.py": index}


def _read(rel: str) -> str | None:
    path = ROOT / rel
    return path.read_text(encoding="utf-8") if path.exists() else None


def model_files(name: str) -> list[str]:
    """The generated files of one declared model."""
    return [f"generated/{name}.py", f"generated/{name}_derivatives.py"]


def expected_files() -> list[str]:
    """Every file ``python -m derive`` writes (declaration order, then the shared files)."""
    return [rel for m in declared.MODELS for rel in model_files(m.name)] + [
        "generated/entries.md", "generated/_native.py", "generated/models.py"]


def provenance_problems(files=None) -> list[str]:
    """Generated files that are missing or whose recorded provenance (``sympy V; inputs sha256 H``, line 2) is
    not the pinned sympy and the hash of the current derivation sources: one message each."""
    import sympy

    current = inputs_hash()
    out = []
    for rel in expected_files() if files is None else files:
        text = _read(rel)
        if text is None:
            out.append(f"{rel} is missing")
            continue
        found = recorded_provenance(text)
        if found is None:
            out.append(f"{rel} records no provenance line (sympy version, inputs sha256)")
        elif found != (sympy.__version__, current):
            out.append(f"{rel} was generated from other derivation sources (recorded sympy {found[0]}, inputs "
                       f"sha256 {found[1][:12]}...; now sympy {sympy.__version__}, {current[:12]}...)")
    return out


def splice(per_model: dict, sections: dict, entries: dict) -> dict[str, str]:
    """Every file to write after deriving some models only: theirs, and the shared files with their sections
    and index entries replaced in the current ones (the other models' kept as they are).

    The shared files record the current inputs hash only once every declared model's own files do (so a tree
    regenerated model by model ends up exactly as one ``python -m derive`` leaves it); until then they keep the
    provenance they had, and ``--check-fast`` reports the models still to regenerate.
    """
    files = {rel: text for f in per_model.values() for rel, text in f.items()}
    old_entries = _read("generated/entries.md")
    old_index = _read("generated/models.py")
    header, old_sections = split_entries(old_entries) if old_entries else (None, {})
    old_items = read_index(old_index) if old_index else {}
    names = [m.name for m in declared.MODELS]
    merged_sections = {n: sections.get(n, old_sections.get(n)) for n in names if n in sections or n in old_sections}
    merged_entries = {n: entries.get(n, old_items.get(n)) for n in names if n in entries or n in old_items}
    others = [rel for n in names if n not in per_model for rel in model_files(n)]
    fresh = not provenance_problems(others) and set(merged_sections) == set(names) == set(merged_entries)
    provenance = None if fresh or old_index is None else old_index.split("\n")[1]
    files.update(shared_files(merged_sections, merged_entries, None if fresh else header, provenance))
    return files


def check_model(name: str, per_model: dict, sections: dict, entries: dict) -> list[str]:
    """What differs between one freshly derived model and ``generated/``: its files, its section of
    ``entries.md``, its entry of ``models.py`` (one message each)."""
    stale = [f"{rel} differs from a fresh generation" for rel, text in per_model[name].items() if _read(rel) != text]
    old_entries, old_index = _read("generated/entries.md"), _read("generated/models.py")
    if old_entries is None or split_entries(old_entries)[1].get(name) != sections[name]:
        stale.append(f"generated/entries.md: the section of {name!r} differs from a fresh generation")
    if old_index is None or read_index(old_index).get(name) != entries[name]:
        stale.append(f"generated/models.py: the entry of {name!r} differs from a fresh generation")
    return stale


def index_problems() -> list[str]:
    """``generated/models.py`` against the declarations: the models in declaration order, their options and
    descriptions (no derivation needed)."""
    text = _read("generated/models.py")
    if text is None:
        return []  # reported as missing
    items = read_index(text)
    out = []
    names = [m.name for m in declared.MODELS]
    if list(items) != names:
        out.append(f"generated/models.py lists {', '.join(items)}; declared are {', '.join(names)}")
    for spec in declared.MODELS:
        d = items.get(spec.name)
        if d is not None and (d.get("options") != spec.resolved() or d.get("description") != spec.description):
            out.append(f"generated/models.py: the options or description of {spec.name!r} are not the declared ones")
    return out


def orphans() -> list[str]:
    """Files in ``generated/`` that belong to no declared model."""
    expected = set(expected_files())
    return sorted(f"generated/{p.name}" for p in (ROOT / "generated").glob("*.py")
                  if p.name != "__init__.py" and f"generated/{p.name}" not in expected)


def render_all(verbose: bool = True, parallel: bool = True) -> dict[str, str]:
    """Every generated file: relative path -> text."""
    return derive_all(verbose, None if parallel else 1)[0]


def _timing_line(timings: dict, names: list[str]) -> str:
    cpu = sum(t.get("cpu", 0.0) for t in timings.values())
    return (f"derive: {len(names)} model{'s' if len(names) != 1 else ''} derived: CPU {cpu:.1f} s in the workers, "
            f"critical path {critical_path(timings, 2):.1f} s of CPU on 2 free cores; wall "
            f"{timings['total']['wall']:.1f} s here (load {os.getloadavg()[0]:.1f}; + start-up)")


def main(argv=None) -> int:
    import sympy

    parser = argparse.ArgumentParser(prog="python -m derive", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="exit 1 if generated/ is stale (with --model: that "
                      "model's files only)")
    mode.add_argument("--check-fast", action="store_true",
                      help=f"exit 1 if generated/ is stale, cheaply: every file's recorded inputs hash against the "
                           f"current derivation sources, the index against the declarations, and one model "
                           f"({FAST_CHECK_MODEL!r}, or --model) regenerated for real and compared byte for byte")
    parser.add_argument("--model", action="append", metavar="NAME",
                        help="derive only this declared model (repeatable; default: every model)")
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
    try:
        chosen = [declared.get(n).name for n in args.model] if args.model else None
    except ValueError as exc:
        print(f"derive: --model: {exc}", file=sys.stderr)
        return 2
    if args.check_fast and chosen is None:
        chosen = [FAST_CHECK_MODEL]
    t0 = time.perf_counter()
    jobs = 1 if args.serial else args.jobs
    problems: list[str] = []
    if args.check_fast:  # the cheap part first: a stale tree fails before any derivation
        problems += provenance_problems() + index_problems()
        problems += [f"{rel} belongs to no declared model (delete it)" for rel in orphans()]
        if problems:
            for line in problems:
                print(f"derive --check-fast: stale: {line} (run `python -m derive`)", file=sys.stderr)
            return 1
    if chosen is None:
        files, models, timings = derive_all(verbose=not args.quiet, jobs=jobs)
        names = list(models)
    else:
        per_model, sections, models, timings = derive_models(chosen, verbose=not args.quiet, jobs=jobs)
        names = chosen
        entries = {n: index_entry(models[n]) for n in names}
        files = splice(per_model, sections, entries)
    cache.store(models, dict(_LOADS_CACHE), timings)
    if not args.quiet:
        print(_timing_line(timings, names))
    dt = time.perf_counter() - t0
    if args.check or args.check_fast:
        if chosen is None:
            problems += [f"{rel} belongs to no declared model (delete it)" for rel in orphans()]
            problems += [f"{rel} differs from a fresh generation" for rel, text in files.items() if _read(rel) != text]
        else:
            for name in names:
                problems += check_model(name, per_model, sections, entries)
            if _read("generated/_native.py") != files["generated/_native.py"]:
                problems.append("generated/_native.py differs from a fresh generation")
        flag = "--check-fast" if args.check_fast else "--check"
        if problems:
            for line in dict.fromkeys(problems):
                print(f"derive {flag}: stale: {line} (run `python -m derive`)", file=sys.stderr)
            return 1
        what = (f"generated/ is up to date ({len(files)} files, every model regenerated" if chosen is None else
                f"generated/ records the current derivation sources in all {len(expected_files())} files; "
                f"{', '.join(names)} regenerated and identical")
        print(f"derive {flag}: {what}, {dt:.1f} s)" if chosen is None else f"derive {flag}: {what} ({dt:.1f} s)")
        return 0
    written = []
    for rel, text in files.items():
        if _read(rel) != text:
            path = ROOT / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            written.append(rel)
    for rel in orphans():
        print(f"derive: note: {rel} belongs to no declared model; delete it", file=sys.stderr)
    print(f"derive: wrote {len(written)} of {len(files)} files in {dt:.1f} s")
    if chosen is not None:
        left = provenance_problems()
        if left:
            print(f"derive: {len(left)} generated files still record other derivation sources; "
                  f"`python -m derive` (or --model for each) regenerates them", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
