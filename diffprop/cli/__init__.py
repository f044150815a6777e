"""The ``diffprop`` command line.

Each sub-command lives in its own module here (``resistance.py``, ``geometry.py``, ...) and
defines ``COMMAND`` (its name), ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``. Modules are discovered automatically. User errors
(:class:`diffprop.errors.DiffpropError`) are printed as one line without a traceback.

Shared arguments: :func:`add_common_arguments` (``--case``, ``--out``, ``--force``,
``--compile-cache``; the help lists the built-in cases) and, for every command that builds a
mesh, :func:`add_mesh_argument` (``--mesh design|verify|NC,MC``, read back with
:func:`mesh_options_from_args`).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from diffprop.cases import builtin_case_descriptions, builtin_cases
from diffprop.errors import CaseError, DiffpropError
from diffprop.io.compile_cache import compilation_cache
from diffprop.io.mesh_case import (
    DEFAULT_MESH_PRESET,
    MESH_PRESETS,
    mesh_options,
    parse_mesh_argument,
    parse_panels_argument,
)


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


def builtin_cases_epilog() -> str:
    """The help text's list of built-in cases, one line each (:mod:`diffprop.cases`)."""
    return "built-in cases (--case NAME):\n" + builtin_case_descriptions()


def add_common_arguments(parser: argparse.ArgumentParser, *, case_required: bool = True) -> None:
    """``--case NAME|PATH``, ``--out DIR`` and ``--force``, shared by every command; the
    command's help then ends with the built-in cases and their one-line descriptions."""
    names = ", ".join(builtin_cases())
    parser.add_argument("--case", required=case_required, metavar="NAME|PATH",
                        help=f"built-in case ({names}; listed below) or path to a case "
                             "TOML file")
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = builtin_cases_epilog()
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output folder (default: a new numbered folder under runs/)")
    parser.add_argument("--force", action="store_true",
                        help="overwrite files already present in --out")
    parser.add_argument("--compile-cache", default=None, metavar="DIR|off",
                        help="folder of JAX's persistent compilation cache, so that a later "
                             "run of the same mesh skips compiling (default: "
                             "$DIFFPROP_COMPILE_CACHE, else ~/.cache/diffprop/jax; 'off' "
                             "turns it off); see diffprop.io.compile_cache")


def add_mesh_argument(parser: argparse.ArgumentParser) -> None:
    """``--mesh design|verify|NC,MC`` for every command that builds a mesh, and ``--panels
    NC,MC``, its deprecated alias; read both with :func:`mesh_options_from_args`. The named
    meshes are :data:`diffprop.io.mesh_case.MESH_PRESETS`; ``--mesh`` overrides the case's
    ``[mesh] preset`` / ``panels`` (precedence: :mod:`diffprop.io.mesh_case`)."""
    presets = "; ".join(f"{name} = {p.chordwise_panels} x {p.radial_panels}: {p.description}"
                        for name, p in MESH_PRESETS.items()).replace("%", "%%")   # argparse
    parser.add_argument("--mesh", default=None, metavar="design|verify|NC,MC",
                        help=f"panel mesh: a named mesh ({presets}) or NC chordwise panels "
                             "on EACH side and MC radial panels (default: the case's [mesh] "
                             f"preset or panels, else {DEFAULT_MESH_PRESET})")
    parser.add_argument("--panels", default=None, metavar="NC,MC",
                        help="deprecated alias of --mesh NC,MC")


def mesh_options_from_args(case, args, **kwargs):
    """:class:`~diffprop.geometry.mesh.MeshOptions` of ``case`` with ``args.mesh`` (or the
    deprecated ``args.panels``) on top; one-line :class:`~diffprop.errors.CaseError` for a bad
    value or for both flags at once. ``kwargs`` go to
    :func:`diffprop.io.mesh_case.mesh_options` (e.g. ``zero_tip_chord``)."""
    mesh_text = getattr(args, "mesh", None)
    panels_text = getattr(args, "panels", None)
    if mesh_text is not None and panels_text is not None:
        raise CaseError("--mesh and --panels both set the mesh: give --mesh only "
                        "(--panels NC,MC is its deprecated alias)")
    if mesh_text is not None:
        mesh = parse_mesh_argument(mesh_text)
    elif panels_text is not None:
        mesh = parse_panels_argument(panels_text)
        print("diffprop: note: --panels is deprecated; use --mesh NC,MC", file=sys.stderr)
    else:
        mesh = None
    return mesh_options(case, mesh=mesh, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="diffprop",
        description="Differentiable panel-method design of marine propellers.",
        epilog=builtin_cases_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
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
