"""The numbered tutorials in ``notebooks/`` run as written against the current API.

Each notebook's code cells are executed in order in one namespace (matplotlib's Agg
backend, no Jupyter needed), from the repository root as the notebooks say. Slow-marked:
the first notebook solves five advance ratios and a reverse-mode gradient on a coarse mesh,
a few minutes with compilation (``python3 -m pytest -m slow tests/test_notebooks.py``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import matplotlib
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run_notebook(path: Path) -> dict:
    """Execute the code cells of ``path`` in order; returns the namespace they leave."""
    cells = json.loads(path.read_text())["cells"]
    namespace: dict = {"__name__": "__notebook__"}
    matplotlib.use("Agg")
    cwd = os.getcwd()
    try:
        os.chdir(ROOT)
        for k, cell in enumerate(cells):
            if cell["cell_type"] == "code":
                source = "".join(cell["source"])
                exec(compile(source, f"{path.name}[cell {k}]", "exec"), namespace)
    finally:
        os.chdir(cwd)
        import matplotlib.pyplot as plt
        plt.close("all")
    return namespace


@pytest.mark.slow
def test_open_water_and_sensitivities_notebook_runs():
    """Notebook 01: the open-water curve is finite and every point converged, and the
    sensitivities are finite, converged and not all zero (a notebook that silently stopped
    differentiating would show a flat map)."""
    ns = run_notebook(ROOT / "notebooks" / "01_open_water_and_sensitivities.ipynb")
    curve = ns["curve"]
    kt = np.asarray(curve.thrust_coefficient)
    assert np.all(np.isfinite(kt)) and np.all(np.isfinite(np.asarray(curve.efficiency)))
    assert np.all(np.diff(kt) < 0.0)                 # thrust falls with J
    assert bool(np.all(np.asarray(curve.kutta_converged)))
    sens = ns["sens"]
    deta = np.asarray(sens["deta"])
    assert deta.shape == (16,) and np.all(np.isfinite(deta))
    assert np.max(np.abs(deta)) > 1e-3
    assert bool(sens["kutta_converged"]) and bool(sens["wake_converged"])
