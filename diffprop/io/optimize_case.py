"""Case section ``[optimize]`` (issue 29): the design problem of ``diffprop optimize``.

    [optimize]
    variables = ["pitch", "skew", "chord", "camber", "thickness"]   # design families
    control_points = 5              # B-spline control points per family, 1 .. 8
    max_iter = 20                   # optimiser iterations (accepted steps), >= 1
    margin = 0.15                   # cavitation: -Cp_min <= sigma_l / (1 + margin), >= 0
    ks_rho = 100.0                  # KS sharpness of the cavitation aggregate, 10 .. 1e4
    thickness_r_R = [0.25, 0.6, 1.0]
    thickness_min_t_D = [0.0347, 0.0187, 0.003]
    skew_extent_max_deg = 50.0      # max - min of the skew distribution
    root_gap_deg = 2.0              # root overlap: c cos(phi) / r < 2 pi / Z - gap
    kkt_tol = 1e-4                  # scaled KKT residual
    step_tol = 1e-6                 # step in the scaled variables
    max_step = 0.25                 # largest step in the scaled variables (inf-norm)
    seed = 0                        # PRNG seed (checkpointed)
    allowable_stress_MPa = 40.0     # reported Taylor root stress: allowable and safety factor
    safety_factor = 1.5

    [optimize.weights]              # objective weights per condition, >= 0, sum 1
    submerged = 0.5
    surface = 0.5

    [optimize.bounds]               # per family [lower, upper] offsets; must contain 0
    chord = [-0.3, 0.2]

    [optimize.second_difference_max]    # per family bound on control-offset 2nd differences
    pitch = 0.05
"""

from __future__ import annotations

import math

from diffprop.design.optimize import DEFAULT_SECOND_DIFFERENCE, OptimizeSettings
from diffprop.design.parameterisation import DEFAULT_BOUNDS, FAMILIES, MULTIPLICATIVE
from diffprop.errors import CaseError
from diffprop.io.case import Case

MAX_CONTROL_POINTS = 8
#: keys of ``[optimize]``
OPTIMIZE_KEYS = ("variables", "control_points", "max_iter", "margin", "ks_rho",
                 "thickness_r_R", "thickness_min_t_D", "skew_extent_max_deg", "root_gap_deg",
                 "kkt_tol", "step_tol", "max_step", "seed", "allowable_stress_MPa",
                 "safety_factor", "weights", "bounds", "second_difference_max")
DEFAULT_VARIABLES = ("pitch", "skew", "chord", "camber", "thickness")


def _list(sec, key, default):
    v = sec._get(key, default)
    if not isinstance(v, (list, tuple)):
        raise sec.error(key, f"= {v!r} must be a list")
    return list(v)


def load_optimize_settings(case: Case, condition_names) -> OptimizeSettings:
    """The ``[optimize]`` section of ``case`` (defaults where absent); ``condition_names``: the
    case's powering conditions (the weights' keys must be among them)."""
    sec = case.section("optimize") if case.has("optimize") else None
    if sec is None:
        from diffprop.io.case import case_from_dict
        sec = case_from_dict({"optimize": {}}, case.file).section("optimize")
    where = f"{case.file}: optimize"
    fams = _list(sec, "variables", list(DEFAULT_VARIABLES))
    if not fams:
        raise CaseError(f"{where}.variables is empty (allowed: a non-empty list of "
                        f"{', '.join(FAMILIES)})")
    for f in fams:
        if f not in FAMILIES:
            raise CaseError(f"{where}.variables: unknown family {f!r} (allowed: "
                            f"{', '.join(FAMILIES)})")
    if len(set(fams)) != len(fams):
        raise CaseError(f"{where}.variables lists a family twice (allowed: each of "
                        f"{', '.join(FAMILIES)} at most once)")
    cp = sec.integer("control_points", default=5, ge=1, le=MAX_CONTROL_POINTS)
    max_iter = sec.integer("max_iter", default=20, ge=1, le=100000)
    margin = sec.number("margin", default=0.15, ge=0.0, le=10.0)
    ks_rho = sec.number("ks_rho", default=100.0, ge=10.0, le=1e4)
    t_r = [float(v) for v in _list(sec, "thickness_r_R", [0.25, 0.6, 1.0])]
    t_min = [float(v) for v in _list(sec, "thickness_min_t_D", [0.0347, 0.0187, 0.003])]
    if len(t_r) != len(t_min):
        raise CaseError(f"{where}.thickness_min_t_D has {len(t_min)} values for "
                        f"{len(t_r)} radii in thickness_r_R (allowed: one per radius)")
    for r in t_r:
        if not (0.0 < r <= 1.0):
            raise CaseError(f"{where}.thickness_r_R: {r:g} is out of range (allowed: 0 < r/R "
                            "<= 1)")
    for t in t_min:
        if not (0.0 < t < 0.2):
            raise CaseError(f"{where}.thickness_min_t_D: {t:g} is out of range (allowed: "
                            "0 < t/D < 0.2)")
    skew_max = sec.number("skew_extent_max_deg", default=50.0, gt=0.0, le=180.0)
    gap = sec.number("root_gap_deg", default=2.0, ge=0.0, lt=60.0)
    kkt = sec.number("kkt_tol", default=1e-4, gt=0.0, le=1.0)
    step_tol = sec.number("step_tol", default=1e-6, gt=0.0, le=1.0)
    max_step = sec.number("max_step", default=0.25, gt=0.0, le=2.0)
    seed = sec.integer("seed", default=0, ge=0)
    allow = sec.number("allowable_stress_MPa", default=40.0, gt=0.0, le=2000.0)
    sf = sec.number("safety_factor", default=1.5, ge=1.0, le=10.0)

    wsec = sec.sub("weights", required=False)
    names = list(condition_names)
    if wsec is None:
        weights = {n: 1.0 / len(names) for n in names}
    else:
        weights = {}
        for k in wsec.keys():
            if k not in names:
                raise CaseError(f"{where}.weights.{k}: no powering condition '{k}' (allowed: "
                                f"{', '.join(names)})")
            weights[k] = wsec.number(k, ge=0.0, le=1.0)
    total = sum(weights.values())
    if not weights or abs(total - 1.0) > 1e-9:
        raise CaseError(f"{where}.weights sum to {total:g} (allowed: weights >= 0 that sum "
                        "to 1)")
    weights = {k: v for k, v in weights.items() if v > 0.0}

    bsec = sec.sub("bounds", required=False)
    bounds = {}
    if bsec is not None:
        for k in bsec.keys():
            if k not in fams:
                raise CaseError(f"{where}.bounds.{k}: not a design variable here (allowed: "
                                f"{', '.join(fams)})")
            v = bsec._get(k, None)
            if (not isinstance(v, (list, tuple)) or len(v) != 2
                    or not all(isinstance(e, (int, float)) and not isinstance(e, bool)
                               for e in v)):
                raise CaseError(f"{where}.bounds.{k} = {v!r} (allowed: [lower, upper])")
            lo, hi = float(v[0]), float(v[1])
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= 0.0 <= hi and lo < hi):
                raise CaseError(f"{where}.bounds.{k} = [{lo:g}, {hi:g}] excludes the start "
                                "(allowed: finite lower <= 0 <= upper, lower < upper)")
            if k in MULTIPLICATIVE and lo <= -1.0:
                raise CaseError(f"{where}.bounds.{k} lower = {lo:g} (allowed: > -1, a "
                                "relative change)")
            bounds[k] = (lo, hi)
    for f in fams:
        bounds.setdefault(f, DEFAULT_BOUNDS[f])

    dsec = sec.sub("second_difference_max", required=False)
    kappa = {}
    if dsec is not None:
        for k in dsec.keys():
            if k not in fams:
                raise CaseError(f"{where}.second_difference_max.{k}: not a design variable "
                                f"here (allowed: {', '.join(fams)})")
            kappa[k] = dsec.number(k, gt=0.0)
        dsec.finish()
    for f in fams:
        kappa.setdefault(f, DEFAULT_SECOND_DIFFERENCE[f])
    sec.finish()
    return OptimizeSettings(
        families=tuple(fams), control_points=cp, bounds=bounds, max_iter=max_iter,
        margin=margin, weights=weights, ks_rho=ks_rho, thickness_r_R=tuple(t_r),
        thickness_min_t_D=tuple(t_min), skew_extent_max_deg=skew_max, root_gap_deg=gap,
        second_difference_max=kappa, kkt_tol=kkt, step_tol=step_tol, max_step=max_step,
        seed=seed, allowable_stress_MPa=allow, safety_factor=sf)


__all__ = ["OPTIMIZE_KEYS", "load_optimize_settings"]
