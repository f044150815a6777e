"""The optional ``[mesh]`` section of a case file -> :class:`diffprop.geometry.mesh.MeshOptions`.

Keys (all optional; unknown keys are errors; defaults are ``MeshOptions()``'s)::

    [mesh]
    preset = "design"            # named panel counts: "design" (20 x 24) | "verify" (30 x 24)
    panels = [20, 24]            # or [NC, MC]: NC chordwise panels on EACH side, MC radial
    chordwise_spacing = "cosine-le" # "cosine-le" | "cosine" | "uniform"
    radial_spacing = "half-cosine"  # "half-cosine" (tip refined) | "cosine" (root, tip) | "uniform"
    tip_r_R = 1.0                # last node row / R, 0.9 .. 1 (closed there by a knife edge)
    hub_panels = [10, 12, 8]     # [upstream axial, downstream axial, circumferential per sector]
    hub_length_D = [0.6, 1.0]    # nose tip to root LE, root TE to tail tip, / D
    hub_cap_ratio = 1.0          # cap length / hub radius, 0.2 .. 5
    wake_panels = 80             # panels per radial strip
    wake_length_D = 4.0          # axial wake length / D, 0.5 .. 20
    wake_first_panel_D = 0.0025  # first wake panel / D (default: TE panel of a 0.4 D chord)
    wake_transition_D = [0.5, 1.5]   # transition region, axial distance from the TE / D
    wake_ultimate_pitch = "mean" # "mean" | "local"
    wake_ultimate_pitch_ratio = 1.0
    wake_contraction = 0.0       # 0 .. 0.3
    tip_closure_span = 0.0125    # pressure Kutta: outer span fraction with the elliptic tip
                                 # loading, 0 .. 0.2 (at least the last strip is closed)

Named meshes (:data:`MESH_PRESETS`, the one table of them)
-----------------------------------------------------------
* ``design`` = 20 x 24 (``MeshOptions()``'s counts): the optimiser's mesh, a design gradient
  for at most 3 forward solves.
* ``verify`` = 30 x 24: the coarsest mesh found whose KT and KQ of DTMB 4119 at J = 0.5 and
  0.833 lie within 1 % of those of a mesh twice as fine each way (60 x 48);
  ``tests/test_mesh_presets.py::test_verify_mesh_meets_the_one_percent_criterion`` (slow).
  Final numbers of the later stages are quoted on it.

A preset sets only the panel counts NC, MC; every other key keeps its own default or value.

Precedence of the panel counts, first match wins:

1. the command line ``--mesh design|verify|NC,MC`` (``mesh=`` of :func:`mesh_options`; the
   older ``--panels NC,MC`` is a deprecated alias of ``--mesh NC,MC``);
2. the case's ``[mesh] panels = [NC, MC]`` or ``[mesh] preset = "..."``: the two name the
   same thing, so a case giving both is an error (one line), not a silent choice;
3. the ``design`` preset.
"""

from __future__ import annotations

from typing import NamedTuple

from diffprop.errors import CaseError
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import Case, Section

__all__ = ["DEFAULT_MESH_PRESET", "MESH_KEYS", "MESH_PRESETS", "MeshPreset", "mesh_label",
           "mesh_options", "parse_mesh_argument", "parse_panels_argument"]


class MeshPreset(NamedTuple):
    """A named mesh: NC chordwise panels on each side, MC radial panels, and what it is for."""

    chordwise_panels: int
    radial_panels: int
    description: str


#: The named meshes (``[mesh] preset``, ``--mesh NAME``): the only place their counts live.
MESH_PRESETS: dict[str, MeshPreset] = {
    "design": MeshPreset(20, 24, "the optimiser's mesh (gradient <= 3 forward solves)"),
    "verify": MeshPreset(30, 24, "KT, KQ within 1 % of a mesh twice as fine (final numbers)"),
}
DEFAULT_MESH_PRESET = "design"
_PANEL_RANGE = (1, 400)

MESH_KEYS = ("preset", "panels", "chordwise_spacing", "radial_spacing", "tip_r_R", "hub_panels",
             "hub_length_D", "hub_cap_ratio", "wake_panels", "wake_length_D",
             "wake_first_panel_D", "wake_transition_D", "wake_ultimate_pitch",
             "wake_ultimate_pitch_ratio", "wake_contraction", "tip_closure_span")


def _int_list(sec: Section, key: str, n: int, lo: int, hi: int):
    if not sec.has(key):
        sec._used.add(key)
        return None
    value = sec._get(key, None)
    if (not isinstance(value, list) or len(value) != n
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        raise sec.error(key, f"= {value!r} must be a list of {n} integers")
    for v in value:
        if not lo <= v <= hi:
            raise sec.error(key, f"= {value!r} is out of range (allowed: each {lo} .. {hi})")
    return tuple(value)


def _float_pair(sec: Section, key: str, lo: float, hi: float, increasing: bool = False):
    if not sec.has(key):
        sec._used.add(key)
        return None
    value = sec._get(key, None)
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise sec.error(key, f"= {value!r} must be a pair of numbers [a, b]")
    for v in value:
        if not lo <= v <= hi:
            raise sec.error(key, f"= {value!r} is out of range (allowed: each {lo:g} .. {hi:g})")
    if increasing and not value[0] < value[1]:
        raise sec.error(key, f"= {value!r} must be increasing (a < b)")
    return float(value[0]), float(value[1])


def _preset_counts(name: str) -> tuple[int, int]:
    preset = MESH_PRESETS[name]
    return preset.chordwise_panels, preset.radial_panels


def mesh_options(case: Case | None, *, mesh: str | tuple[int, int] | None = None,
                 panels: tuple[int, int] | None = None,
                 zero_tip_chord: bool | None = None) -> MeshOptions:
    """MeshOptions from the case's ``[mesh]`` section (defaults where absent), then ``mesh``.

    ``mesh``: a preset name (``"design"``, ``"verify"``; :data:`MESH_PRESETS`), a pair
    ``(NC, MC)`` or the text of ``--mesh`` (``"verify"``, ``"30,24"``); it overrides the case's
    panel counts (precedence in the module docstring). ``panels``: ``(NC, MC)``, the older
    spelling of ``mesh``; give at most one of the two.
    """
    if mesh is not None and panels is not None:
        raise CaseError("give the panel counts once: mesh or panels, not both")
    override = _mesh_counts(mesh if mesh is not None else panels)
    opts = MeshOptions(zero_tip_chord=zero_tip_chord)
    nc, mc = _preset_counts(DEFAULT_MESH_PRESET)
    opts = opts.replace(chordwise_panels=nc, radial_panels=mc)
    if case is not None and case.has("mesh"):
        sec = case.section("mesh")
        changes = {}
        preset = sec._get("preset", None)
        if preset is not None:
            if not isinstance(preset, str) or preset not in MESH_PRESETS:
                raise sec.error("preset", f"= {preset!r} must be one of "
                                          f"{', '.join(map(repr, MESH_PRESETS))}")
            if sec.has("panels"):
                raise sec.error("preset", f"= {preset!r} and panels both set the panel counts: "
                                          "give one of them")
            changes["chordwise_panels"], changes["radial_panels"] = _preset_counts(preset)
        pair = _int_list(sec, "panels", 2, *_PANEL_RANGE)
        if pair is not None:
            changes["chordwise_panels"], changes["radial_panels"] = pair
        changes["chordwise_spacing"] = sec.choice("chordwise_spacing",
                                                  ("cosine-le", "cosine", "uniform"),
                                                  default=opts.chordwise_spacing)
        changes["radial_spacing"] = sec.choice("radial_spacing",
                                               ("cosine", "half-cosine", "uniform"),
                                               default=opts.radial_spacing)
        changes["tip_r_R"] = sec.number("tip_r_R", default=opts.tip_r_R, ge=0.9, le=1.0)
        hub = _int_list(sec, "hub_panels", 3, 3, 400)
        if hub is not None:
            (changes["hub_upstream_panels"], changes["hub_downstream_panels"],
             changes["hub_circumferential_panels"]) = hub
            if min(hub[0], hub[1]) < 3:
                raise sec.error("hub_panels", "axial counts must be >= 3")
        lengths = _float_pair(sec, "hub_length_D", 0.05, 10.0)
        if lengths is not None:
            changes["hub_upstream_D"], changes["hub_downstream_D"] = lengths
        changes["hub_cap_ratio"] = sec.number("hub_cap_ratio", default=opts.hub_cap_ratio,
                                              ge=0.2, le=5.0)
        changes["wake_panels"] = sec.integer("wake_panels", default=opts.wake_panels,
                                             ge=1, le=2000)
        changes["wake_length_D"] = sec.number("wake_length_D", default=opts.wake_length_D,
                                              ge=0.5, le=20.0)
        changes["wake_first_panel_D"] = sec.number("wake_first_panel_D", default=None,
                                                   gt=0.0, le=1.0)
        trans = _float_pair(sec, "wake_transition_D", 0.0, 20.0, increasing=True)
        if trans is not None:
            changes["wake_transition_D"] = trans
        changes["wake_ultimate_pitch"] = sec.choice("wake_ultimate_pitch", ("mean", "local"),
                                                    default=opts.wake_ultimate_pitch)
        changes["wake_ultimate_pitch_ratio"] = sec.number(
            "wake_ultimate_pitch_ratio", default=opts.wake_ultimate_pitch_ratio, ge=0.2, le=5.0)
        changes["wake_contraction"] = sec.number("wake_contraction",
                                                 default=opts.wake_contraction, ge=0.0, le=0.3)
        changes["tip_closure_span"] = sec.number("tip_closure_span",
                                                 default=opts.tip_closure_span, ge=0.0, le=0.2)
        sec.finish()
        opts = opts.replace(**changes)
    if override is not None:
        opts = opts.replace(chordwise_panels=override[0], radial_panels=override[1])
    return opts


def _mesh_counts(mesh) -> tuple[int, int] | None:
    """(NC, MC) of a ``mesh`` argument of :func:`mesh_options` (None stays None)."""
    if mesh is None:
        return None
    if isinstance(mesh, str):
        mesh = parse_mesh_argument(mesh)
        if isinstance(mesh, str):
            return _preset_counts(mesh)
        return mesh
    lo, hi = _PANEL_RANGE
    try:
        nc, mc = mesh
    except (TypeError, ValueError):
        raise CaseError(f"mesh {mesh!r} must be a named mesh ({', '.join(MESH_PRESETS)}) "
                        "or a pair (NC, MC)") from None
    if not all(isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi
               for v in (nc, mc)):
        raise CaseError(f"mesh {mesh!r}: NC, MC must be integers in {lo} .. {hi}")
    return int(nc), int(mc)


def _panel_pair(text: str) -> tuple[int, int] | None:
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = tuple(int(p) for p in parts)
    except ValueError:
        return None
    lo, hi = _PANEL_RANGE
    if len(values) != 2 or not all(lo <= v <= hi for v in values):
        return None
    return values


def parse_panels_argument(text: str, flag: str = "--panels") -> tuple[int, int]:
    """``--panels NC,MC`` -> (NC, MC); one-line CaseError otherwise."""
    values = _panel_pair(text)
    if values is None:
        lo, hi = _PANEL_RANGE
        raise CaseError(f"{flag} {text!r} must be two integers NC,MC in {lo} .. {hi} "
                        "(NC chordwise panels per side, MC radial panels)")
    return values


def parse_mesh_argument(text: str, flag: str = "--mesh") -> str | tuple[int, int]:
    """``--mesh design|verify|NC,MC`` -> the preset name or (NC, MC); one-line CaseError
    otherwise (naming the flag, the presets and the allowed counts)."""
    name = str(text).strip()
    if name in MESH_PRESETS:
        return name
    values = _panel_pair(name)
    if values is None:
        lo, hi = _PANEL_RANGE
        raise CaseError(f"{flag} {text!r} must be a named mesh ({' or '.join(MESH_PRESETS)}) "
                        f"or two integers NC,MC in {lo} .. {hi} (NC chordwise panels per "
                        "side, MC radial panels)")
    return values


def mesh_label(options: MeshOptions) -> str:
    """``"verify (30 x 24)"`` where the counts are a preset's, else ``"36 x 24"``."""
    counts = (options.chordwise_panels, options.radial_panels)
    size = f"{counts[0]} x {counts[1]}"
    for name in MESH_PRESETS:
        if _preset_counts(name) == counts:
            return f"{name} ({size})"
    return size
