"""The body matrix's LU solve (diffprop.bem.solver.lu_solve) and its adjoint."""

import re

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np
import pytest

import diffprop  # noqa: F401  (float64)
from diffprop.bem import solver


@pytest.mark.parametrize("n", [1, 6, 257])
def test_equals_jax_scipy_lu_solve_to_the_bit(n):
    """The same LAPACK factorisation (of A^T) and triangular solves as jax.scipy.linalg's
    lu_factor / lu_solve of A^T with the other ``trans``, only with the factors handed over
    transposed: the results are equal to every bit, for both transposes and for vector and
    matrix right-hand sides, and solve the system to round-off."""
    rng = np.random.default_rng(n)
    a = jnp.asarray(rng.standard_normal((n, n)) + 2.0 * np.eye(n))
    factors = solver.factorise(a)
    lu, pivots = jsl.lu_factor(a.T)
    np.testing.assert_array_equal(factors.lu, lu)
    for shape in ((n,), (n, 3)):
        b = jnp.asarray(rng.standard_normal(shape))
        for transpose in (False, True):
            x = solver.lu_solve(factors, b, transpose=transpose)
            assert x.shape == b.shape
            np.testing.assert_array_equal(
                x, jsl.lu_solve((lu, pivots), b, trans=int(not transpose)))
            residual = (a.T if transpose else a) @ x - b
            assert float(jnp.abs(residual).max()) < 1e-11 * n


def test_the_factors_reach_lapack_without_a_copy():
    """The point of the function: XLA:CPU hands LAPACK the N x N factors as a bitcast of
    their row-major buffer, where jax.scipy.linalg.lu_solve makes it copy them into
    column-major order in every program that solves (docstring: 0.09 s at N = 4 352)."""
    n = 64
    a = jnp.asarray(np.random.default_rng(0).standard_normal((n, n)) + 2.0 * np.eye(n))
    factors = solver.factorise(a)
    _, pivots = jsl.lu_factor(a.T)
    b = jnp.ones((n, 2))

    def square_copies(fn):
        """Instructions of the compiled program that write an N x N array: a copy, a
        transpose or a fused loop (a bitcast writes nothing)."""
        text = jax.jit(fn).lower(factors, b).compile().as_text()
        pattern = re.compile(rf"= f64\[{n},{n}\]\{{[0-9,]+\}} (copy|transpose|fusion)\(")
        return [line for line in text.splitlines() if pattern.search(line)]

    for transpose in (False, True):
        assert square_copies(lambda f, b, t=transpose: solver.lu_solve(f, b, transpose=t)) == []
    # the check can fail: the library's own solve does copy the square factors
    assert square_copies(lambda f, b: jsl.lu_solve((f.lu, pivots), b)) != []


def test_linear_solve_gradient_against_finite_differences():
    """linear_solve's adjoint (the transposed solve) against central differences of
    x(A, b) = A^-1 b in a random direction of both A and b (float64, step 1e-6: the
    truncation error is O(1e-12), far below the 1e-8 tolerance)."""
    rng = np.random.default_rng(3)
    n = 12
    a = jnp.asarray(rng.standard_normal((n, n)) + 3.0 * np.eye(n))
    b = jnp.asarray(rng.standard_normal(n))
    w = jnp.asarray(rng.standard_normal(n))
    da, db = jnp.asarray(rng.standard_normal((n, n))), jnp.asarray(rng.standard_normal(n))

    def objective(a, b):
        return w @ solver.linear_solve(a, solver.factorise(a), b)

    ga, gb = jax.grad(objective, argnums=(0, 1))(a, b)
    h = 1e-6
    fd = (objective(a + h * da, b + h * db) - objective(a - h * da, b - h * db)) / (2 * h)
    ad = jnp.sum(ga * da) + gb @ db
    assert abs(float(ad - fd)) <= 1e-8 * max(1.0, abs(float(fd)))
