"""The lifting line of the efficiency-bound check (benchmarks/studies/lifting_line_bound.py) against
vortex-cylinder limits and momentum theory; docs/validation.md's "What efficiency a drag
line allows" rests on it."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks" / "studies"))
from lifting_line_bound import LiftingLine, helix_velocity, optimum, scaled  # noqa: E402


def test_many_helices_give_the_semi_infinite_vortex_cylinder():
    """Z = 60 helices of unit circulation starting in the plane x = 0 approach a
    semi-infinite vortex cylinder. At its end plane: outside the cylinder (r > r_v) u_a = 0
    and u_t = Z / (4 pi r) (half of Stokes' far-wake swirl Z / (2 pi r)); inside (r < r_v)
    u_t = 0 and u_a = -Z / (2 p), p the axial pitch (half of the infinite cylinder's
    gamma = Z / p). Tolerance 1e-3 relative: the discrete helices' ripple at 0.2 r_v from
    the nearest one and the 40-turn truncation (end effect ~ (r_v / 40 p)^2)."""
    z, rc = 60, 0.6
    rv = np.array([0.4, 0.8])
    tan_beta = 0.24 / rv
    ua, ut = helix_velocity(rc, rv, tan_beta, z)
    pitch = 2 * np.pi * rv * tan_beta
    assert abs(ut[0] / (z / (4 * np.pi * rc)) - 1) < 1e-3
    assert abs(ua[1] / (-z / (2 * pitch[1])) - 1) < 1e-3
    assert abs(ua[0]) < 1e-3 * abs(ua[1]) and abs(ut[1]) < 1e-3 * ut[0]


def test_optimum_beats_other_circulations_and_is_stationary():
    """Coarse line (8 strips, 20 turns at 48 segments): the numerical Betz-Lerbs optimum gives
    a higher eta at the same KT than the measured circulation's shape and an elliptic one,
    each with its own converged wake pitch; and at the optimum's pitch, moving the circulation
    along any direction that keeps KT to first order raises KQ (second-order change > 0,
    first-order below 1e-6 of KQ: SLSQP's stationarity)."""
    kt = 0.157

    def line():
        return LiftingLine(0.833, 8, 1e6, True, turns=20, per_turn=48)

    best = line()
    gamma, change = optimum(best, kt, False)
    assert change < 1e-5
    eta_best = best.forces(gamma, False)[2]
    r = np.linspace(0.2, 1.0, 41)
    for shape in (np.sqrt(np.clip((r - 0.2) * (1 - r), 0, None)),       # elliptic on the span
                  np.interp(r, [0.2, 0.5, 0.7, 0.9, 1.0], [0.016, 0.033, 0.031, 0.025, 0.0])):
        other = line()
        g_other, _ = scaled(other, r, shape, kt, False)
        assert abs(other.forces(g_other, False)[0] - kt) < 1e-8
        assert other.forces(g_other, False)[2] < eta_best - 1e-3
    # stationarity at fixed pitch
    rng = np.random.default_rng(3)
    kq0 = best.forces(gamma, False)[1]
    eps = 1e-7
    grad_t = np.array([(best.forces(gamma + eps * e, False)[0]
                        - best.forces(gamma - eps * e, False)[0]) / (2 * eps)
                       for e in np.eye(len(gamma))])
    for _ in range(3):
        d = rng.normal(size=len(gamma))
        d -= grad_t * (d @ grad_t) / (grad_t @ grad_t)        # keeps KT to first order
        d *= 1e-3 / np.abs(d).max()
        up, down = (best.forces(gamma + s * d, False)[1] for s in (1.0, -1.0))
        assert abs(up - down) / 2 < 1e-6 * kq0                 # first order vanishes
        assert (up + down) / 2 > kq0                            # a minimum, not a saddle


def test_many_blades_approach_momentum_theory_with_swirl():
    """Z = 40 blades, hub image, J = 0.833:
    the optimum's inviscid eta at KT = 0.157 is the actuator disk's on the annulus outside
    the hub, 2 / (1 + sqrt(1 + C_T)) with C_T = 8 KT / (pi J^2 (1 - 0.2^2)) = 0.883, less
    the swirl loss u_t / (omega r) = (V + u_a) u_a / (omega r)^2 of 2-3 % at these radii
    (momentum theory with rotation). Measured 0.854 with 12 strips, 10 turns at 400; this coarse
    line (6 strips, 8 turns at 320, pitch to 1e-4) gives 0.855; tolerance: between 0.84 and
    0.87."""
    line = LiftingLine(0.833, 6, 1e6, True, blades=40, turns=8, per_turn=320)
    gamma, change = optimum(line, 0.157, False, tol=1e-4)
    eta = line.forces(gamma, False)[2]
    assert change < 1e-4
    assert 0.84 < eta < 0.87
