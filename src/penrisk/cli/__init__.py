"""The ``penrisk`` console command: thin subcommands over functions a notebook can import.

Each subcommand is a module here with ``HELP`` (one line), ``DESCRIPTION``,
``configure(parser)`` and ``run(args) -> int``.  Modules import their heavy libraries
(numba, xarray, matplotlib) inside ``run``, so ``penrisk --help`` and a warm start stay fast.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import importlib
import sys

from penrisk.errors import InputError

COMMANDS = {
    "simulate": "penrisk.cli.simulate",
    "presets": "penrisk.cli.presets",
    "compare": "penrisk.cli.compare",
    "run": "penrisk.cli.run",
    "query": "penrisk.cli.query",
    "report": "penrisk.cli.report",
    "sensitivity": "penrisk.cli.sensitivity",
    "calibrate": "penrisk.cli.calibrate",
    "diagnose": "penrisk.cli.diagnose",
    "bench": "penrisk.cli.bench",
}


class CLIError(InputError):
    """A user error: printed as ``penrisk: error: ...`` with exit status 2, no traceback."""


def check_outputs(*paths, plot=None, json=None) -> None:
    """Refuse output files that cannot be written, before anything is computed.

    Every path given (None: not asked for) needs an existing, writable directory and no
    directory in its place (:func:`penrisk.io.files.check_writable`, raising
    :class:`~penrisk.errors.OutputError`); ``json`` may also be ``-`` (standard output) and
    ``plot`` has to be a ``.png``.  A typo in a directory name should cost nothing, not a
    finished run.
    """
    from pathlib import Path

    from penrisk.io.files import check_writable

    for p in paths:
        check_writable(p or None, overwrite=True)
    check_writable(json or None, "--json", overwrite=True, stdout_ok=True)
    check_writable(plot or None, "--plot", overwrite=True)
    if plot and Path(plot).suffix.lower() != ".png":
        raise CLIError(f"--plot {plot}: the plot is a PNG; give a file name ending in .png")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="penrisk",
        description="Landing risk for planetary penetrator probes: simulate impacts with the "
                    "semi-empirical two-body model, hold it against drop tests, and run "
                    "Monte Carlo campaigns.",
    )
    from penrisk import __version__
    parser.add_argument("--version", action="version", version=f"penrisk {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, modname in COMMANDS.items():
        module = importlib.import_module(modname)
        p = sub.add_parser(name, help=module.HELP, description=module.DESCRIPTION,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        module.configure(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from penrisk.io.files import is_stdout, stdout_for_data
    # `--json -`: the JSON is standard output; everything else printed goes to stderr.
    data_out = stdout_for_data() if is_stdout(getattr(args, "json", None)) else \
        contextlib.nullcontext()
    try:
        with data_out:
            return int(args._run(args) or 0)
    except InputError as exc:
        # Every error penrisk raises for bad input says what is wrong and what would be
        # valid; a traceback would only hide that.  Anything else is a bug: let it show.
        print(f"penrisk {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # `penrisk presets | head`: the reader left; stop quietly like other Unix tools.
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except KeyboardInterrupt:
        print(f"penrisk {args.command}: interrupted", file=sys.stderr)
        return 130


def console() -> int:
    """The ``penrisk`` command itself: :func:`main`, after which the process only exits.

    The objects numba, llvmlite and xarray leave behind are then handed to the operating
    system instead of the interpreter's last garbage collection, which took 0.2-0.3 s of
    every command (0.04 s frozen, measured on a `penrisk run`'s imports).  Every file
    penrisk writes is closed before :func:`main` returns; the interpreter still runs its
    exit handlers.  Not for :func:`main` called in-process, whose process goes on.
    """
    status = main()
    gc.freeze()
    return status


if __name__ == "__main__":
    sys.exit(console())
