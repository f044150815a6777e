"""Simple closed and lifting bodies with analytic answers, for solver tests."""

import jax.numpy as jnp
import numpy as np


def sphere_nodes(n_polar: int, n_azimuth: int, radius: float = 1.0):
    """Latitude-longitude grid (n_polar+1, n_azimuth+1, 3), polar axis z, normals outward."""
    t = np.linspace(0.0, np.pi, n_polar + 1)
    p = np.linspace(0.0, 2.0 * np.pi, n_azimuth + 1)
    tt, pp = np.meshgrid(t, p, indexing="ij")
    return jnp.asarray(radius * np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp),
                                          np.cos(tt)], -1))


def elliptic_wing(n_chord: int, n_span: int, aspect_ratio: float = 8.0,
                  thickness_ratio: float = 0.06, n_wake: int = 24, wake_length: float = 30.0,
                  le_power: float = 1.0):
    """Elliptic planform (root chord 1, straight quarter-chord line), NACA 4-digit symmetric
    section, in the blade mesh convention: i = TE lower -> LE -> TE upper, j = span (-b/2 ..
    b/2, cosine spacing). Flow along +x, lift along +z. Returns (nodes, wake_nodes, span, area).
    """
    span = aspect_ratio * np.pi / 4.0
    s = np.linspace(0.0, np.pi, n_span + 1)
    y = -0.5 * span * np.cos(s)
    chord = np.sqrt(np.clip(1.0 - (2.0 * y / span) ** 2, 0.0, None))
    xc = 0.5 * (1.0 - np.cos(np.pi * (np.arange(n_chord + 1) / n_chord) ** le_power))
    half = 5.0 * thickness_ratio * (0.2969 * np.sqrt(xc) - 0.1260 * xc - 0.3516 * xc**2
                                    + 0.2843 * xc**3 - 0.1036 * xc**4)
    xs = np.concatenate([xc[::-1], xc[1:]])
    zs = np.concatenate([-half[::-1], half[1:]])
    x = (xs[:, None] - 0.25) * chord[None, :]
    z = zs[:, None] * chord[None, :]
    nodes = np.stack([x, np.broadcast_to(y, x.shape), z], -1)
    xw = np.concatenate([[0.0], np.geomspace(0.02, wake_length, n_wake)])
    wake = nodes[0][None, :, :] + xw[:, None, None] * np.array([1.0, 0.0, 0.0])
    return jnp.asarray(nodes), jnp.asarray(wake), span, np.pi * span / 4.0
