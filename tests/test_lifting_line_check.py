"""The Biot-Savart segments of the lifting-line check (benchmarks/studies/kutta_joukowski.py),
against closed forms; the check's conclusions in docs/validation.md rest on them."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks" / "studies"))
from kutta_joukowski import segment_velocity  # noqa: E402


def test_square_ring_centre_and_long_line():
    """A square ring of side a and circulation Gamma induces 2 sqrt(2) Gamma / (pi a) at its
    centre, along the right-hand normal (Katz & Plotkin sec. 2.11); a segment 1e4 long at
    distance 1 from its middle gives Gamma / (2 pi d) to 1e-8 (the finite-length factor is
    1 - 2e-8). Tolerance 1e-12 for the ring: the formula is exact, round-off only."""
    a, gamma = 2.0, 3.0
    c = np.array([[0, 0, 0], [a, 0, 0], [a, a, 0], [0, a, 0]], float)   # counter-clockwise in x-y
    u = segment_velocity(np.array([[a / 2, a / 2, 0.0]]), c, np.roll(c, -1, 0), np.full(4, gamma))
    np.testing.assert_allclose(u[0], [0, 0, 2 * np.sqrt(2) * gamma / (np.pi * a)], atol=1e-12)
    line = segment_velocity(np.array([[0.0, 1.0, 0.0]]), np.array([[-5e3, 0, 0]]),
                            np.array([[5e3, 0, 0]]), np.array([gamma]))
    np.testing.assert_allclose(line[0], [0, 0, gamma / (2 * np.pi)], rtol=1e-7)


def test_points_on_a_segment_line_get_no_velocity():
    """On the segment's own line the kernel is singular; the check evaluates at strip centres
    on its own straight bound segments, which must contribute zero, not NaN."""
    u = segment_velocity(np.array([[0.5, 0, 0], [2.0, 0, 0]]), np.array([[0.0, 0, 0]]),
                         np.array([[1.0, 0, 0]]), np.array([1.0]))
    assert np.all(np.isfinite(u)) and np.all(u == 0.0)
