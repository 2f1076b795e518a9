"""``rpcsym models``: the generated models (``--model NAME`` of every command that builds a vehicle)."""
from __future__ import annotations

import argparse

from rpcsym.cli.common import add_json_argument, print_json
from rpcsym.model.catalog import available_models, resolve_model

NAME = "models"
HELP = "list the generated models (options, states, parameters) that --model NAME selects"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``[--json]``."""
    add_json_argument(parser)


def run(args: argparse.Namespace) -> int:
    """One block per model; ``--json`` prints ``{"default": NAME, "models": [{"name", "description",
    "options", "states", "parameters", "cyclic", "kernel", "kernel_reason", "native_cache"}, ...]}`` (``kernel``:
    ``native``, the compiled C kernel, or ``python``, and why: :mod:`rpcsym.cli.kernel_info`)."""
    from rpcsym.cli.kernel_info import kernel_line, kernel_status

    models = available_models()
    default = resolve_model(None)
    status = {name: kernel_status(name) for name in models}
    if args.json:
        print_json({"default": default, "models": [{**m.to_dict(), **status[m.name]} for m in models.values()]})
        return 0
    for i, m in enumerate(models.values()):
        if i:
            print()
        mark = " (default)" if m.name == default else ""
        print(f"{m.name}{mark}: {m.description}")
        print("  options:    " + (", ".join(f"{k}={v}" for k, v in m.options.items()) or "-"))
        print(f"  states:     {', '.join(m.states)} ({len(m.states)} coordinates; cyclic: "
              f"{', '.join(m.cyclic) or '-'})")
        print(f"  parameters: {', '.join(m.parameters)}")
        print(f"  kernel:     {kernel_line(status[m.name])}")
    return 0
