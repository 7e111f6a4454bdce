"""The unknowns' fit on MuJoCo's system-identification toolbox (``mujoco.sysid``, the ``sysid``
extra): bounded parameters, a residual from rollouts of the whole twin with its chips in the
loop, MuJoCo's least squares, and the fit's intervals.

The thesis's calibration targets are scalars (a speed, a time constant, an overshoot, a final
value, a torque), not time series, so sysid's ``build_residual_fn`` (which compares a rollout's
MuJoCo sensors with a measured series) does not fit them: the residual here is a function of the
sysid signature ``(x, params) -> (residuals, predictions, records)`` that runs the twin's own
procedures (calibration/targets.py) and returns each target's error in units of its tolerance.
``mujoco.sysid.optimize`` minimises it with ``mujoco.minimize.least_squares`` (the ``"mujoco"``
backend), given a finite-difference Jacobian whose steps are a few per cent of each parameter:
the twin's figures are quantised by encoder counts and the 1.5e-8 default step sees only that.

The intervals: with as many scalar targets as unknowns there is no residual left to estimate a
noise level from, which ``calculate_intervals`` does (n - p degrees of freedom); each target's
tolerance stands in as its 95% bound instead, so a parameter's half-width is how far it moves,
the others refitted, before the targets (linearised) move by their tolerance.
:func:`tolerance_intervals` is ``calculate_intervals`` with that known noise level, keeping its
treatment of directions the targets cannot see: an infinite interval, never a pretended one.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from model.params import RobotParams

try:
    from mujoco import sysid
except ImportError:  # pragma: no cover - the message names the extra
    sysid = None

SYSID_MISSING = "twin calibrate needs mujoco's system-identification toolbox: pip install 'durham-synchro-twin[sysid]'"
FD_RELATIVE_STEP = 0.03  # of each parameter's value: above the encoder's quantisation of every figure
PROBE_RELATIVE_STEP = 0.5  # a held parameter's probe (identifiability): a change its bounds allow
MAX_ITERATIONS = 8
MU_FACTOR = 4.0  # MuJoCo's regulariser grows by this after a rejected step (its default 1.26 spends a rollout on each)


class SysidMissing(RuntimeError):
    """``mujoco.sysid`` or one of its extra's packages is not installed (one-line message)."""


def require_sysid():
    """The ``mujoco.sysid`` module, or SysidMissing naming the extra."""
    if sysid is None or not hasattr(sysid, "optimize"):
        raise SysidMissing(SYSID_MISSING)
    return sysid


@dataclass(frozen=True)
class Unknown:
    """One fitted unknown: its parameter path (as in model/fitted.py), a first guess, bounds,
    its unit and what it is."""

    key: str
    first_guess: float
    bounds: tuple[float, float]
    unit: str
    label: str


@dataclass
class Fit:
    """A least-squares fit: the unknowns, the values found, the residuals (in tolerances) and the
    Jacobian at them, and the intervals (95% half-widths) and covariance from it."""

    unknowns: tuple[Unknown, ...]
    values: dict[str, float]
    residuals: np.ndarray
    residual_names: tuple[str, ...]
    jacobian: np.ndarray
    covariance: np.ndarray
    half_widths: np.ndarray
    evaluations: int
    extra: dict = field(default_factory=dict)

    @property
    def correlation(self) -> np.ndarray:
        """The parameters' correlation matrix (NaN where a variance is infinite or zero)."""
        s = np.sqrt(np.abs(np.diag(self.covariance)))
        with np.errstate(invalid="ignore", divide="ignore"):
            c = self.covariance / np.outer(s, s)
        c[~np.isfinite(c)] = np.nan
        return c

    def interval(self, key: str) -> tuple[float, float]:
        k = [u.key for u in self.unknowns].index(key)
        return self.values[key] - self.half_widths[k], self.values[key] + self.half_widths[k]


def clipped_interval(value: float, half_width: float, bounds: tuple[float, float]) -> tuple[float, float, bool]:
    """The 95% interval ``value +/- half_width`` cut to the unknown's ``bounds`` (a value outside
    its bounds is no possible value): (low, high, whether either end was cut)."""
    low, high = value - half_width, value + half_width
    clipped_low, clipped_high = max(low, bounds[0]), min(high, bounds[1])
    return clipped_low, clipped_high, bool(clipped_low != low or clipped_high != high)


def with_values(params: RobotParams, values: dict[str, float]) -> RobotParams:
    """``params`` with the ``drive.*`` unknowns set (the floors' are the scene's, not here)."""
    drive = {key.split(".", 1)[1]: float(v) for key, v in values.items() if key.startswith("drive.")}
    return params.with_changes(drive=drive) if drive else params


def parameter_dict(unknowns: Sequence[Unknown], start: dict[str, float] | None = None):
    """The unknowns as a sysid ParameterDict (bounds from each Unknown), at ``start`` or their first guesses."""
    sid = require_sysid()
    start = start or {}
    return sid.ParameterDict({u.key: sid.Parameter(u.key, start.get(u.key, u.first_guess), u.bounds[0], u.bounds[1])
                              for u in unknowns})


def fd_jacobian(evaluate: Callable[[np.ndarray], np.ndarray], x: np.ndarray, r: np.ndarray,
                bounds: tuple[np.ndarray, np.ndarray], relative_step: float = FD_RELATIVE_STEP,
                central: bool = False) -> np.ndarray:
    """Forward (or ``central``) differences with steps of ``relative_step`` of each value (a
    forward step away from the upper bound; a central one shortened to stay inside the bounds)."""
    x = np.asarray(x, float).ravel()
    lo, hi = bounds
    jac = np.zeros((len(r), len(x)))
    for k in range(len(x)):
        step = relative_step * max(abs(x[k]), 1e-2 * (hi[k] - lo[k]))
        if x[k] + step > hi[k]:
            step = -step
        xh = x.copy()
        xh[k] += step
        if central and x[k] - abs(step) >= lo[k]:
            xl = x.copy()
            xl[k] -= step
            jac[:, k] = (evaluate(xh) - evaluate(xl)) / (2 * step)
        else:
            jac[:, k] = (evaluate(xh) - r) / step
    return jac


def tolerance_intervals(jac: np.ndarray, lambda_zero: float = 1e-12, v_zero: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(covariance, 95% half-widths) of parameters fitted to residuals in units of their
    tolerances, each tolerance a 95% bound (sigma = 1/1.96): ``calculate_intervals``'s
    eigen-decomposition with that noise level; a parameter moved along a direction that no
    target sees gets an infinite half-width."""
    h = jac.T @ jac
    lam, v = np.linalg.eigh(h)
    lam_max = max(float(lam.max()), 1e-300)
    zero = lam / lam_max < lambda_zero
    sigma2 = (1 / 1.96) ** 2
    half = np.zeros(len(lam))
    for j in range(len(lam)):
        comp = v[j, :] / max(np.abs(v[j, :]).max(), 1e-300)
        if np.any(zero & (np.abs(comp) >= v_zero)):
            half[j] = np.inf
        else:
            half[j] = 1.96 * np.sqrt(sigma2 * np.sum(np.where(zero, 0.0, v[j, :] ** 2 / np.where(zero, 1.0, lam))))
    inv = v @ np.diag(np.where(zero, 0.0, 1.0 / np.where(zero, 1.0, lam))) @ v.T
    cov = sigma2 * inv
    for j in np.nonzero(np.isinf(half))[0]:
        cov[j, :] = cov[:, j] = np.nan
        cov[j, j] = np.inf
    return cov, half


def least_squares(unknowns: Sequence[Unknown], residuals: Callable[[dict[str, float]], np.ndarray],
                  names: Sequence[str], start: dict[str, float] | None = None,
                  max_iterations: int = MAX_ITERATIONS, noise: str = "tolerance",
                  relative_step: float = FD_RELATIVE_STEP, smoothness_check: bool = False,
                  xtol: float = 1e-3, central: bool = False) -> Fit:
    """Fit ``unknowns`` to ``residuals(values)`` with ``mujoco.sysid.optimize`` (MuJoCo's least
    squares, the Jacobian from :func:`fd_jacobian`), then the intervals from a fresh Jacobian at
    the optimum: ``noise="tolerance"``, residuals in units of their tolerances
    (:func:`tolerance_intervals`); ``"estimated"``, many residuals of one unknown noise level
    (a recorded series): ``mujoco.sysid.calculate_intervals``. ``smoothness_check``: an unknown
    the residual is not smooth in gets an infinite interval (``extra["rough"]`` names them).
    ``xtol``: the relative step at which the least squares stops (the scalar targets' tolerances
    need no finer than 1e-3; a log's intervals do). ``central``: central differences (twice the
    runs; a narrow valley's curvature, which forward differences of a few per cent misjudge)."""
    sid = require_sysid()
    keys = [u.key for u in unknowns]
    initial = parameter_dict(unknowns, start)
    bounds = initial.get_bounds()
    counter = [0]

    def evaluate(x: np.ndarray) -> np.ndarray:
        counter[0] += 1
        return np.asarray(residuals(dict(zip(keys, np.asarray(x, float).ravel()))), float)

    def residual_fn(x, params, **_):
        x = np.asarray(x, float)
        if x.ndim == 1 or x.shape[1] == 1:
            return [evaluate(x).reshape(-1, *x.shape[1:])], None, None
        return [np.column_stack([evaluate(x[:, k]) for k in range(x.shape[1])])], None, None

    def jacobian(x, r):
        return fd_jacobian(evaluate, x, np.asarray(r).ravel(), bounds, relative_step, central)

    scale = np.array([max(abs(u.first_guess), 0.1 * (u.bounds[1] - u.bounds[0])) for u in unknowns])
    opt, _ = sid.optimize(initial, residual_fn, optimizer="mujoco", verbose=False, max_iters=max_iterations,
                          jacobian=jacobian, x_scale=scale, xtol=xtol, mu_factor=MU_FACTOR,
                          output=io.StringIO())  # the backend's iteration log, kept off the command's output
    x = opt.as_vector()
    r = evaluate(x)
    jac = fd_jacobian(evaluate, x, r, bounds, relative_step, central)
    cov, half = tolerance_intervals(jac) if noise == "tolerance" else sid.calculate_intervals([r], jac)
    fit = Fit(tuple(unknowns), dict(zip(keys, map(float, x))), r, tuple(names), jac, cov, half, counter[0])
    if smoothness_check:
        # An unknown whose Jacobian column changes by more than half with a 3x larger step: the
        # residual is not smooth in it at the interval's scale (a stick-slip's jump), so a
        # linearised interval would pretend; it gets none (len(unknowns) more runs).
        wide = fd_jacobian(evaluate, x, r, bounds, 3 * relative_step, central)
        change = np.linalg.norm(wide - jac, axis=0) / np.maximum(np.linalg.norm(jac, axis=0), 1e-300)
        fit.extra["rough"] = [k for k, c in zip(keys, change) if c > 0.5]
        fit.half_widths[change > 0.5] = np.inf
        fit.evaluations = counter[0]
    return fit


def sub_intervals(fit: Fit, keys: Sequence[str], rows: Sequence[int],
                  columns: dict[str, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(covariance, 95% half-widths) of ``keys`` alone refitted (the other unknowns held),
    from the fit's Jacobian restricted to ``rows``; ``columns`` adds held parameters' Jacobian
    columns by key (a probe's), to ask whether the targets would determine them too."""
    columns = columns or {}
    index = [u.key for u in fit.unknowns]
    jac = np.column_stack([fit.jacobian[list(rows), index.index(k)] if k in index else columns[k][list(rows)]
                           for k in keys])
    return tolerance_intervals(jac)
