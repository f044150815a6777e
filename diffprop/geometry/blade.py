"""Key-blade surface grid: sections wrapped on cylinders with pitch, skew and rake (pure JAX).

Placement (docs/architecture.md, Carlton ch. 3). At radius r with pitch P, pitch angle
``phi = atan(P / (2 pi r))``, chord c, projected skew angle theta_s (rad, positive against the
rotation) and generator-line rake x_R (positive aft):

    x_m     = x_R + r theta_s tan(phi)  = x_R + theta_s P / (2 pi)     (skew-induced rake)
    x       = x_m + xi sin(phi) - eta cos(phi)
    r theta = r theta_s + xi cos(phi) + eta sin(phi)
    y = r cos(theta),  z = rotation * r sin(theta)

with xi the chordwise offset from mid-chord (-c/2 leading edge, +c/2 trailing edge) and eta the
offset normal to the nose-tail line, positive toward the back (both from
:func:`diffprop.geometry.sections.section_coordinates`, scaled by c). Every point of the section
at radius r lies on the cylinder of that radius (the section is "wrapped", not a flat plate).
A left-handed propeller (``rotation = -1``) is the exact mirror ``z -> -z``.

Node grid ``(2*NC + 1, MC + 1, 3)`` (mesh contract): i = 0 trailing edge on the face, i = NC
leading edge, i = 2 NC trailing edge on the back (the same point as i = 0: the trailing edge is
closed, ``trailing_edge="close"`` in the section library); j = 0 root (r = r_hub, on the hub
cylinder), j = MC tip row.

Tip treatment: the thickness on the last node row is forced to 0. With a zero tip chord
(DTMB 4119) and ``tip_r_R = 1`` the last row also has zero chord, so it collapses to one point
and the last strip's panels are triangles. With a finite tip chord (HSP-5) or ``tip_r_R < 1``
the blade is closed by a knife edge: face and back meet on the tip section's mean line.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from diffprop.geometry import radial, sections
from diffprop.geometry.propeller import Propeller

__all__ = [
    "CHORDWISE_SPACINGS",
    "RADIAL_SPACINGS",
    "chordwise_stations",
    "radial_stations",
    "place_on_cylinders",
    "node_radii_R",
    "blade_section_table",
    "blade_nodes",
]

def _cosine(k):
    return 0.5 * (1.0 - np.cos(np.pi * k))


_CHORDWISE_RULES = {
    "cosine": _cosine,
    # cosine in u = k^2: the first node at x ~ (pi / NC^2)^2 / 4, a fraction of the
    # leading-edge radius, so the suction peak is resolved (docs/validation.md)
    "cosine-le": lambda k: _cosine(k**2),
    "uniform": lambda k: k,
}
_RADIAL_RULES = {
    "cosine": _cosine,
    "half-cosine": lambda k: np.sin(0.5 * np.pi * k),
    "uniform": lambda k: k,
}
CHORDWISE_SPACINGS = tuple(_CHORDWISE_RULES)
RADIAL_SPACINGS = tuple(_RADIAL_RULES)


def _stations(n_panels: int, spacing, rules: dict, what: str, count: str) -> np.ndarray:
    """Fractions 0 .. 1 of the n_panels + 1 nodes from a named rule of ``rules`` (k = i / n,
    ends set exactly) or a user sequence (strictly increasing from 0 to 1)."""
    if isinstance(spacing, str):
        if spacing not in rules:
            raise ValueError(f"{what} spacing {spacing!r} must be one of {tuple(rules)}"
                             " or a sequence")
        x = np.array(rules[spacing](np.arange(n_panels + 1) / n_panels), dtype=float)
        x[0], x[-1] = 0.0, 1.0
        return x
    x = np.asarray(spacing, dtype=float)
    if (x.ndim != 1 or x.size != n_panels + 1 or x[0] != 0.0 or x[-1] != 1.0
            or np.any(np.diff(x) <= 0.0)):
        raise ValueError(f"{what} spacing sequence must have {count} + 1 values increasing"
                         " 0 .. 1")
    return x


def chordwise_stations(n_panels: int, spacing="cosine") -> np.ndarray:
    """Chord fractions x/c of the NC + 1 section nodes, LE (0) to TE (1), static numpy.

    ``"cosine"``: ``x = (1 - cos(pi k / NC)) / 2`` (refined at both edges); ``"cosine-le"``:
    ``x = (1 - cos(pi (k / NC)^2)) / 2`` (much finer at the leading edge); ``"uniform"``; or a
    user sequence (strictly increasing from 0 to 1).
    """
    return _stations(n_panels, spacing, _CHORDWISE_RULES, "chordwise", "NC")


def radial_stations(n_panels: int, spacing="cosine") -> np.ndarray:
    """Fractions s in [0, 1] of the MC + 1 radial node rows between root (0) and tip row (1).

    ``"cosine"``: ``(1 - cos(pi k / MC)) / 2``, refined toward root and tip; ``"half-cosine"``:
    ``sin(pi k / (2 MC))``, refined toward the tip only; ``"uniform"``; or a user sequence.
    """
    return _stations(n_panels, spacing, _RADIAL_RULES, "radial", "MC")


def node_radii_R(hub_radius_ratio, tip_r_R: float, fractions: np.ndarray):
    """r/R of the node rows: ``hub + (tip_r_R - hub) s`` (the first row is exactly the hub)."""
    hub = jnp.asarray(hub_radius_ratio, dtype=float)
    s = jnp.asarray(fractions, dtype=float)
    r = hub + (tip_r_R - hub) * s
    return r.at[0].set(hub)


def place_on_cylinders(r_m, pitch_m, skew_rad, rake_m, xi_m, eta_m, rotation: int = 1):
    """Cartesian points of section offsets (xi, eta) wrapped on the cylinder r (module doc).

    ``r_m, pitch_m, skew_rad, rake_m`` broadcast against ``xi_m, eta_m``; returns (..., 3).
    """
    two_pi_r = 2.0 * math.pi * r_m
    hyp = jnp.sqrt(pitch_m * pitch_m + two_pi_r * two_pi_r)
    sin_phi = pitch_m / hyp
    cos_phi = two_pi_r / hyp
    x_mid = rake_m + skew_rad * pitch_m / (2.0 * math.pi)
    x = x_mid + xi_m * sin_phi - eta_m * cos_phi
    arc = r_m * skew_rad + xi_m * cos_phi + eta_m * sin_phi
    theta = arc / r_m
    y = r_m * jnp.cos(theta)
    z = rotation * r_m * jnp.sin(theta)
    return jnp.stack(jnp.broadcast_arrays(x, y, z), axis=-1)


def blade_section_table(propeller: Propeller, r_R, *, zero_tip_chord: bool):
    """Interpolated distributions at the node radii plus the thickness ratio ``t_c``.

    Returns ``(BladeTable at r_R, t_c)``; ``t_c`` is finite at a zero-chord tip
    (:func:`radial.thickness_chord_ratio`) and forced to 0 on the last row (tip closure).
    """
    hub = propeller.hub_radius_ratio
    tab = radial.interpolate_table(propeller.table, r_R, hub_radius_ratio=hub,
                                   zero_tip_chord=zero_tip_chord)
    t_c = radial.thickness_chord_ratio(propeller.table, r_R, hub_radius_ratio=hub,
                                       zero_tip_chord=zero_tip_chord)
    t_c = t_c.at[-1].set(0.0)
    return tab, t_c


def blade_nodes(propeller: Propeller, r_R, x_c, *, zero_tip_chord: bool):
    """Key-blade node grid ``(2 NC + 1, MC + 1, 3)`` in metres (module docstring).

    ``r_R``: node-row radii (MC + 1,), the first equal to the hub ratio; ``x_c``: chordwise
    stations (NC + 1,) from 0 to 1 (static). Differentiable w.r.t. the propeller's table,
    diameter and hub ratio.
    """
    tab, t_c = blade_section_table(propeller, r_R, zero_tip_chord=zero_tip_chord)
    face, back = sections.section_coordinates(
        np.asarray(x_c, dtype=float), t_c, tab.f_c, propeller.thickness_form, propeller.meanline,
        trailing_edge="close")
    # identical end points: LE and TE of face and back are one node each
    le = 0.5 * (face[:, 0, :] + back[:, 0, :])
    te = 0.5 * (face[:, -1, :] + back[:, -1, :])
    face = face.at[:, 0, :].set(le).at[:, -1, :].set(te)
    back = back.at[:, 0, :].set(le).at[:, -1, :].set(te)
    # i = 0 .. NC: face TE -> LE; i = NC .. 2 NC: back LE -> TE
    around = jnp.concatenate([face[:, ::-1, :], back[:, 1:, :]], axis=1)   # (MC+1, 2NC+1, 2)
    diameter = propeller.diameter_m
    chord = (tab.c_D * diameter)[:, None]
    xi = (around[..., 0] - 0.5) * chord
    eta = around[..., 1] * chord
    r_m = (jnp.asarray(r_R) * 0.5 * diameter)[:, None]
    pitch = (tab.P_D * diameter)[:, None]
    skew = jnp.deg2rad(tab.skew_deg)[:, None]
    rake = (tab.rake_D * diameter)[:, None]
    pts = place_on_cylinders(r_m, pitch, skew, rake, xi, eta, propeller.rotation)
    return jnp.swapaxes(pts, 0, 1)                                         # (2NC+1, MC+1, 3)
