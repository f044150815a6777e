"""Solver checks on bodies with known answers: a sphere and an elliptic wing."""

import jax.numpy as jnp
import numpy as np
import pytest
from _shapes import elliptic_wing, sphere_nodes

import diffprop  # noqa: F401  (float64)
from diffprop.bem import solver


def _sphere_cp_error(n_polar, n_azimuth):
    body = solver.BemBody((sphere_nodes(n_polar, n_azimuth),), None, 1)
    panels = solver.body_panels(body)
    mats = solver.assemble_body(body, solver.near_lists(body))
    sol = solver.solve_flow(body, mats, solver.factorise(mats.dipole),
                            jnp.broadcast_to(jnp.array([1.0, 0.0, 0.0]), panels.centroids.shape),
                            density=1.0)
    c = panels.centroids / jnp.linalg.norm(panels.centroids, axis=-1, keepdims=True)
    exact = 1.0 - 2.25 * (1.0 - c[:, 0] ** 2)
    cp = sol.pressure / 0.5
    pole_rows = np.zeros((n_polar, n_azimuth), bool)
    pole_rows[0] = pole_rows[-1] = True
    err = np.abs(np.asarray(cp - exact))[~pole_rows.ravel()]
    row_sums = np.asarray(2.0 * np.pi - mats.dipole.sum(axis=1))
    return err.max(), row_sums


def test_sphere_pressure_and_convergence_order():
    """Sphere in uniform flow, Cp = 1 - 9/4 sin^2(theta) (potential flow, e.g. Katz & Plotkin
    sec. 3.13). Tolerance 0.03 on ~1150 panels away from the pole rows (issue 4); the error of a
    constant-strength method with centroid collocation falls like h^1..h^2, so the observed
    order between 512 and 1152 panels must be at least 1 (measured ~1.7)."""
    e_coarse, _ = _sphere_cp_error(16, 32)
    e_fine, row_sums = _sphere_cp_error(24, 48)
    assert e_fine <= 0.03
    order = np.log(e_coarse / e_fine) / np.log(24 / 16)
    assert order >= 1.0, order
    # Gauss: the solid angle of a closed surface seen from a point on it is -2 pi.
    np.testing.assert_allclose(row_sums, -2.0 * np.pi, atol=2e-3)


@pytest.fixture(scope="module")
def wing_system():
    nodes, wake, span, area = elliptic_wing(24, 20, thickness_ratio=0.06)
    body = solver.BemBody((nodes,), wake, 1)
    near = solver.near_lists(body)
    mats = solver.assemble_body(body, near)
    return body, mats, solver.factorise(mats.dipole), solver.assemble_wake(body, near), area


def _wing_cl(wing_system, alpha_deg, kutta):
    body, mats, factors, w, area = wing_system
    panels = solver.body_panels(body)
    a = np.radians(alpha_deg)
    inflow = jnp.broadcast_to(jnp.array([np.cos(a), 0.0, np.sin(a)]), panels.centroids.shape)
    sol = solver.solve_flow(body, mats, factors, inflow, w, density=1.0, kutta=kutta)
    force, _ = solver.integrate_forces(panels, sol.pressure)
    lift = force[2] * np.cos(a) - force[0] * np.sin(a)
    return float(lift / (0.5 * area)), sol


@pytest.mark.parametrize("kutta", ["linear", "pressure", "pressure-te"])
def test_elliptic_wing_lift_slope(wing_system, kutta):
    """Elliptic wing, AR = 8, 6 % thick: lift slope within 5 % of the lifting-line value
    2 pi AR / (AR + 2) (issue 4). Lifting-surface theory lies a few percent below lifting
    line and thickness adds a few percent, so 5 % is the resolution of the comparison, not of
    the solver. Checks the Kutta condition, the wake doublet sign and the force signs."""
    cl0, _ = _wing_cl(wing_system, 0.0, kutta)
    cl3, sol = _wing_cl(wing_system, 3.0, kutta)
    slope = (cl3 - cl0) / np.radians(3.0)
    lifting_line = 2 * np.pi * 8 / 10
    assert abs(cl0) < 1e-6
    assert abs(slope / lifting_line - 1.0) < 0.05, slope / lifting_line
    assert bool(sol.kutta_converged)
    if kutta != "linear":
        # equal pressure up to the radial dissipation of the pressure forms (measured 3.6e-4
        # and 3.8e-4 of the local dynamic pressure on these 20 strips)
        assert float(sol.kutta_residual) < 1e-3
    # positive lift <=> positive jump phi_upper - phi_lower
    assert float(jnp.min(sol.wake_jump)) > 0.0


def test_trailing_edge_extrapolation_recovers_the_edge_value(wing_system):
    """"pressure-te" extrapolates each side's pressure from its last two panels linearly in
    sqrt(s) to the edge (s the arc length from the trailing edge along the strip's mid-line).
    A field p = 3 + 2 sqrt(s) must come back as 3 on every strip and side, tip strips of
    vanishing chord included (to rounding, 1e-12). The weights are positive and finite, and
    the two panels' centres computed independently here (from the panel grid of the face: rows
    0, 1; of the back: rows 2 NC - 1, 2 NC - 2) confirm the row convention."""
    body = wing_system[0]
    w_face, w_back = (np.asarray(w) for w in solver.trailing_edge_extrapolation(body))
    nodes = np.asarray(body.patches[0])
    mid = 0.5 * (nodes[:, 1:] + nodes[:, :-1])
    seg = np.linalg.norm(np.diff(mid, axis=0), axis=-1)          # (2 NC, MC)
    for w, rows in ((w_face, (0, 1)), (w_back, (-1, -2))):
        assert np.all(np.isfinite(w)) and np.all(w > 0)
        s1 = 0.5 * seg[rows[0]]
        s2 = seg[rows[0]] + 0.5 * seg[rows[1]]
        p1, p2 = 3.0 + 2.0 * np.sqrt(s1), 3.0 + 2.0 * np.sqrt(s2)
        np.testing.assert_allclose(p1 + w * (p1 - p2), 3.0, atol=1e-12)


def test_case_key_selects_the_kutta_form():
    """``[bem] kutta`` accepts the three forms and rejects anything else with a one-line error
    naming the file, the key and the allowed values."""
    import tomllib

    from diffprop.errors import CaseError
    from diffprop.io.case import builtin_case_path, case_from_dict
    from diffprop.io.openwater_case import load_openwater_case

    path = builtin_case_path("dtmb4119")
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    for form in ("pressure", "linear", "pressure-te"):
        case = case_from_dict({**data, "bem": {"kutta": form}}, path)
        assert load_openwater_case(case).settings.kutta == form
    with pytest.raises(CaseError) as err:
        load_openwater_case(case_from_dict({**data, "bem": {"kutta": "edge"}}, path))
    msg = str(err.value)
    assert "\n" not in msg and "kutta" in msg and "pressure-te" in msg and "dtmb4119" in msg
