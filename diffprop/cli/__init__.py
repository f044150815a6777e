"""The ``diffprop`` command line.

Each sub-command lives in its own module here (``resistance.py``, ``geometry.py``, ...) and
defines ``COMMAND`` (its name), ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``. Modules are discovered automatically. User errors
(:class:`diffprop.errors.DiffpropError`) are printed as one line without a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from diffprop.errors import DiffpropError
from diffprop.io.compile_cache import compilation_cache


def _command_modules():
    pkg = importlib.import_module("diffprop.cli")
    mods = []
    for info in pkgutil.iter_modules(pkg.__path__):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"diffprop.cli.{info.name}")
        if hasattr(mod, "COMMAND") and hasattr(mod, "run"):
            mods.append(mod)
    return sorted(mods, key=lambda m: getattr(m, "ORDER", 100))


def add_common_arguments(parser: argparse.ArgumentParser, *, case_required: bool = True) -> None:
    """``--case NAME|PATH``, ``--out DIR`` and ``--force``, shared by every command."""
    parser.add_argument("--case", required=case_required, metavar="NAME|PATH",
                        help="built-in case name or path to a case TOML file")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output folder (default: a new numbered folder under runs/)")
    parser.add_argument("--force", action="store_true",
                        help="overwrite files already present in --out")
    parser.add_argument("--compile-cache", default=None, metavar="DIR|off",
                        help="folder of JAX's persistent compilation cache, so that a later "
                             "run of the same mesh skips compiling (default: "
                             "$DIFFPROP_COMPILE_CACHE, else ~/.cache/diffprop/jax; 'off' "
                             "turns it off); see diffprop.io.compile_cache")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="diffprop",
        description="Differentiable panel-method design of marine propellers.",
    )
    from diffprop import __version__

    parser.add_argument("--version", action="version", version=f"diffprop {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for mod in _command_modules():
        p = sub.add_parser(mod.COMMAND, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with compilation_cache(getattr(args, "compile_cache", None)):
            return int(args._run(args) or 0)
    except DiffpropError as exc:
        print(f"diffprop: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
