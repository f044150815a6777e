"""The optional ``[mesh]`` section of a case file -> :class:`diffprop.geometry.mesh.MeshOptions`.

Keys (all optional; unknown keys are errors; defaults are ``MeshOptions()``'s)::

    [mesh]
    panels = [20, 24]            # [NC, MC]: NC chordwise panels on EACH side, MC radial panels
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

The command-line ``--panels NC,MC`` overrides ``panels``.
"""

from __future__ import annotations

from diffprop.errors import CaseError
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import Case, Section

__all__ = ["MESH_KEYS", "mesh_options", "parse_panels_argument"]

MESH_KEYS = ("panels", "chordwise_spacing", "radial_spacing", "tip_r_R", "hub_panels",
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


def mesh_options(case: Case | None, *, panels: tuple[int, int] | None = None,
                 zero_tip_chord: bool | None = None) -> MeshOptions:
    """MeshOptions from the case's ``[mesh]`` section (defaults where absent), then ``panels``."""
    opts = MeshOptions(zero_tip_chord=zero_tip_chord)
    if case is not None and case.has("mesh"):
        sec = case.section("mesh")
        changes = {}
        pair = _int_list(sec, "panels", 2, 1, 400)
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
    if panels is not None:
        opts = opts.replace(chordwise_panels=int(panels[0]), radial_panels=int(panels[1]))
    return opts


def parse_panels_argument(text: str) -> tuple[int, int]:
    """``--panels NC,MC`` -> (NC, MC); one-line CaseError otherwise."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = tuple(int(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 2 or not all(1 <= v <= 400 for v in values):
        raise CaseError(f"--panels {text!r} must be two integers NC,MC in 1 .. 400 "
                        "(NC chordwise panels per side, MC radial panels)")
    return values
