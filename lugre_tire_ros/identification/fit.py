"""Fitting tire parameters to measured forces: nonlinear least squares over the model's series run.

The residual is the model's forces minus the measured ones, each channel divided by its measured
peak (a row without a sample of a channel is no residual), minimised by
scipy.optimize.least_squares within the schema's bounds; the covariance s^2 (J^T J)^-1 at the
optimum gives each parameter's 95 % interval and the correlations, and each free parameter a
verdict: determined, at a bound, or not determined by this log, with the reason. scipy is
imported here only (the node never loads this module); no rclpy here.
Guides: doc/friction.md (fit), doc/vehicle-fit.md (the verdicts).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import re
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import UserError
from ..params import AXLE_PARAMETERS, AXLES, SPECS, ParameterError, validate

#: Pairs correlated above this are reported: this input hardly tells them apart. A parameter of
#: such a pair whose interval is also wider than CORRELATED_HALF_WIDTH of its value is not
#: determined (its interval, marginal, already holds its partner's uncertainty: a correlated pair
#: both of whose intervals are tight is determined, with the warning).
CORRELATION_WARNING = 0.95
CORRELATED_HALF_WIDTH = 0.1
#: 95 % two-sided normal quantile.
Z95 = 1.959963984540054
#: A parameter whose 95 % interval is wider than its value (half-width above this
#: fraction) is not determined.
IDENTIFIABLE_HALF_WIDTH = 0.5
#: A 95 % half-width below this fraction of the value is of zero width: no noise could make
#: it so, only an active bound or a kink of the model (the friction bound, mu_s = mu_k) that
#: the Jacobian sits on.
ZERO_WIDTH = 1e-9
#: Fitted forces that explain less than this share of every channel's sum of squares
#: (against the zero-force predictor) are no measurement of the tire: every free parameter
#: is then not determined.
EXPLAINED_MIN = 0.5
#: A log the model reproduces to this fraction of its sum of squares has no noise
#: to give an interval.
EXACT_FIT = 1e-12
#: A value within this fraction of a bound's distance scale (max(|bound|, 1)) is at the bound.
AT_BOUND = 1e-6
DETERMINED, AT_A_BOUND, NOT_DETERMINED = "determined", "at a bound", "not determined by this log"
#: Residual of a parameter set the schema rejects (mu_s < mu_k on the way): a wall for the solver.
REJECTED_RESIDUAL = 1.0e3
#: The fit's parameters: the friction law and load (not the stepping, the wiring or the vehicle).
TIRE = (
    "kappa",
    "patch_length",
    "sigma0",
    "sigma1",
    "sigma2",
    "mu_k",
    "mu_s",
    "stribeck_velocity",
    "stribeck_exponent",
    "friction_level",
)
FITTABLE = (
    TIRE
    + ("normal_force", "wheel_radius")
    + tuple(f"{axle}.{name}" for axle in AXLES for name in TIRE if name in AXLE_PARAMETERS)
)


@dataclass(frozen=True)
class FreeParameter:
    """One fitted value: a scalar parameter, or component `index` of an array parameter."""

    name: str  # as printed: mu_k, sigma0[1]
    parameter: str  # schema name
    index: int | None = None

    def value(self, params: dict) -> float:
        """Its value in params (an unset axle override: the shared parameter's)."""
        value = current(params, self.parameter)
        return float(value if self.index is None else value[self.index])

    def bounds(self) -> tuple[float, float]:
        spec = SPECS[self.parameter]
        lower = -np.inf if spec.minimum is None else float(spec.minimum)
        return lower, np.inf if spec.maximum is None else float(spec.maximum)


def current(params: dict, name: str):
    """params[name], or for an unset axle override (front.NAME) the shared NAME it falls back
    to."""
    value = params[name]
    return params[SPECS[name].fallback] if value is None and SPECS[name].fallback else value


def free_parameters(text: str) -> list[FreeParameter]:
    """Parse --free: comma-separated names; an array parameter alone frees all its components,
    name[i] one. UserError for anything else."""
    free: list[FreeParameter] = []
    for item in filter(None, (part.strip() for part in text.split(","))):
        match = re.fullmatch(r"([a-z_0-9.]+)(?:\[(\d+)\])?", item)
        name = match.group(1) if match else item
        if name not in SPECS:
            raise UserError(
                f"--free: '{item}' is not a parameter (fittable: {', '.join(FITTABLE)})"
            )
        if name not in FITTABLE:
            raise UserError(f"--free: '{name}' cannot be fitted (fittable: {', '.join(FITTABLE)})")
        spec = SPECS[name]
        if spec.kind == "float[]":
            indices = range(spec.length) if match.group(2) is None else [int(match.group(2))]
            for index in indices:
                if index >= spec.length:
                    raise UserError(f"--free: '{item}': {name} has {spec.length} components")
                free.append(FreeParameter(f"{name}[{index}]", name, index))
        elif match.group(2) is not None:
            raise UserError(f"--free: '{item}': {name} is not an array")
        else:
            free.append(FreeParameter(name, name))
    if not free:
        raise UserError("--free: name at least one parameter")
    if len({p.name for p in free}) != len(free):
        raise UserError("--free: a parameter is named twice")
    return free


def with_values(params: dict, free: list[FreeParameter], x) -> dict:
    """params with the free values set to x, validated (ParameterError if the set is invalid)."""
    changes: dict = {}
    for parameter, value in zip(free, np.asarray(x, float).tolist()):
        if parameter.index is None:
            changes[parameter.parameter] = value
        else:
            components = list(
                changes.get(parameter.parameter, current(params, parameter.parameter))
            )
            components[parameter.index] = value
            changes[parameter.parameter] = components
    return validate(changes, base=params)


class Verdict(NamedTuple):
    """What a log says of one free parameter: status (DETERMINED, AT_A_BOUND or
    NOT_DETERMINED) and why."""

    status: str
    reason: str = ""


@dataclass(frozen=True)
class FitResult:
    """What the fit found: per free parameter its start, value, standard error and 95 % interval;
    the correlation matrix; per channel the residual RMS before and after (measured units) and the
    share of the measured signal's sum of squares the model explains, against the zero-force
    predictor (1 - sum r^2 / sum y^2), before and after."""

    free: list[FreeParameter]
    initial: np.ndarray
    values: np.ndarray
    std: np.ndarray  # inf where the input does not determine the parameter
    correlation: np.ndarray
    rms_before: np.ndarray
    rms_after: np.ndarray
    explained_before: np.ndarray
    explained_after: np.ndarray
    evaluations: int  # model runs (the Jacobian's included)
    params: dict  # the fitted parameter set

    @property
    def half_width(self) -> np.ndarray:
        return Z95 * self.std

    def correlated_pairs(self) -> list[tuple[str, str, float]]:
        n = len(self.free)
        return [
            (self.free[i].name, self.free[j].name, float(self.correlation[i, j]))
            for i in range(n)
            for j in range(i + 1, n)
            if math.isfinite(self.correlation[i, j])
            and abs(self.correlation[i, j]) > CORRELATION_WARNING
        ]

    def verdicts(self, clamped: dict[str, str] | None = None) -> list[Verdict]:
        """Each free parameter's verdict: not determined, all of them, when the fitted forces
        explain less than EXPLAINED_MIN of every channel; else the first that applies of: at a
        bound of the schema; an unbounded interval; an interval of zero width (a bound or a kink of
        the model reached); an interval wider than the value; clamped[name] (a reason the caller
        found, e.g. friction acting as a clamp); a correlation above CORRELATION_WARNING with
        another free parameter and an interval wider than CORRELATED_HALF_WIDTH of the value."""
        clamped = clamped or {}
        # no noise: a zero width is the truth's
        exact = bool(np.all(self.explained_after >= 1.0 - EXACT_FIT))
        best = float(np.max(self.explained_after))
        if best < EXPLAINED_MIN:
            return [
                Verdict(
                    NOT_DETERMINED,
                    f"the fitted forces explain {100 * max(best, 0.0):.0f} % of the measured "
                    "signal (against zero force): this log does not measure the tire",
                )
                for _ in self.free
            ]
        partners = {}
        for first, second, rho in self.correlated_pairs():
            partners.setdefault(
                first, f"correlated with {second} ({rho:+.3f}): this log hardly tells them apart"
            )
            partners.setdefault(
                second, f"correlated with {first} ({rho:+.3f}): this log hardly tells them apart"
            )
        out = []
        excess = _excess_map(self.free) - np.eye(len(self.free))
        for row, (parameter, value, half) in enumerate(
            zip(self.free, self.values.tolist(), self.half_width.tolist())
        ):
            bound = next(
                (
                    b
                    for b in parameter.bounds()
                    if math.isfinite(b) and abs(value - b) <= AT_BOUND * max(abs(b), 1.0)
                ),
                None,
            )
            partner = float(excess[row] @ self.values) if excess[row].any() else None
            if bound is not None:
                out.append(Verdict(AT_A_BOUND, f"at the bound {bound:.6g} of its range"))
            elif partner is not None and value - partner <= AT_BOUND * max(abs(partner), 1.0):
                out.append(
                    Verdict(AT_A_BOUND, "at mu_k (mu_s >= mu_k): no Stribeck peak in this log")
                )
            elif not math.isfinite(half):
                out.append(
                    Verdict(NOT_DETERMINED, "unbounded interval: the forces do not change with it")
                )
            elif half <= ZERO_WIDTH * abs(value) and not exact:
                out.append(
                    Verdict(
                        NOT_DETERMINED,
                        "interval of zero width: a bound or a kink of the model reached",
                    )
                )
            elif half > IDENTIFIABLE_HALF_WIDTH * abs(value):
                out.append(Verdict(NOT_DETERMINED, "interval wider than the value"))
            elif parameter.name in clamped:
                out.append(Verdict(NOT_DETERMINED, clamped[parameter.name]))
            elif parameter.name in partners and half > CORRELATED_HALF_WIDTH * abs(value):
                out.append(Verdict(NOT_DETERMINED, partners[parameter.name]))
            else:
                out.append(Verdict(DETERMINED))
        return out


@dataclass(frozen=True)
class Problem:
    """Model forces of a parameter set at the measured samples:
    model_forces(params) -> (R, C), measured (R, C)."""

    model_forces: Callable[[dict], np.ndarray]
    measured: np.ndarray


def fit(
    params: dict,
    free: list[FreeParameter],
    model_forces: Callable[[dict], np.ndarray],
    measured: np.ndarray,
    workers: int | None = None,
    coarse: Problem | None = None,
) -> FitResult:
    """Least-squares fit of the free parameters: model_forces(params) -> (R, C) at the rows of
    measured (R, C). The start is params' own values (clipped into the bounds). The Jacobian's
    columns (one model run each) run on `workers` forked processes (default: the cores, at most
    the free parameters; the result does not depend on it). The iteration stops once the next
    Gauss-Newton step would move every parameter by less than CONVERGED_STEP of its standard
    error (from the Jacobian at the current point), or after MAX_EVALUATIONS model runs.

    coarse: a cheaper problem on a part of the log (windows of it), fitted first from the start;
    from its solution one Gauss-Newton step on the whole log, kept if the next step by the same
    Jacobian (a chord step) is below the noise as above (the intervals then come from that
    Jacobian, one step before the solution); else the iteration continues on the whole log."""
    try:
        from scipy.optimize import least_squares
    except ImportError:
        raise UserError(
            "fit needs scipy (pip install 'lugre_tire_ros[fit]', or apt install python3-scipy)"
        ) from None

    measured = np.asarray(measured, float)
    whole = Problem(model_forces, measured)
    # the solver's coordinates x: the values = to_values @ x (mu_s as its excess over
    # mu_k when both are free)
    to_values = _excess_map(free)
    value_lower, value_upper = (np.array(side) for side in zip(*(p.bounds() for p in free)))
    initial_values = np.clip([p.value(params) for p in free], value_lower, value_upper)
    excess = np.any(to_values != np.eye(len(free)), axis=1)
    lower, upper = np.where(excess, 0.0, value_lower), value_upper
    initial = np.clip(np.linalg.solve(to_values, initial_values), lower, upper)
    # each parameter scaled by its start (dogbox: about 40 % fewer model runs than trf here)
    scale_x = np.where(
        initial != 0.0, np.abs(initial), np.where(excess, 0.1 * np.abs(initial_values), 1.0)
    )
    workers = min(len(free), os.cpu_count() or 1) if workers is None else workers
    runs = [0]

    def solve(problem: Problem, x0: np.ndarray, known: list[tuple[np.ndarray, np.ndarray]] = ()):
        """least_squares on problem from x0: (x, residual, Jacobian) at the solution; known:
        residuals already computed, [(x, f)]."""
        residuals = _residuals(params, free, problem, to_values)
        cache = {tuple(x): f for x, f in known}
        last: dict = {}
        with _Columns(residuals, workers) as columns:

            def evaluate(x):
                if tuple(x) not in cache:
                    runs[0] += 1
                    cache.clear()
                    cache[tuple(x)] = residuals(x)
                return cache[tuple(x)]

            def jacobian(x):
                f0 = evaluate(x)
                steps, shifted = _difference_points(x, upper)
                runs[0] += len(shifted)
                last["jac"] = _difference_jacobian(f0, columns.map(shifted), steps)
                return last["jac"]

            def converged(intermediate_result) -> None:
                x, f = intermediate_result.x, intermediate_result.fun
                if _below_noise(
                    _gauss_newton_step(last["jac"], f, x, lower, upper), last["jac"], f
                ):
                    raise StopIteration

            solution = least_squares(
                evaluate,
                x0,
                jac=jacobian,
                bounds=(lower, upper),
                x_scale=scale_x,
                method="dogbox",
                max_nfev=MAX_EVALUATIONS,
                callback=converged,
            )
        return solution.x, solution.fun, solution.jac

    if coarse is None:
        start = _residuals(params, free, whole, to_values)(initial)
        runs[0] += 1
        x, residual, jac = solve(whole, initial, [(initial, start)])
    else:
        rough, _, _ = solve(coarse, initial)
        residuals = _residuals(params, free, whole, to_values)
        steps, shifted = _difference_points(rough, upper)
        # the start's residual beside the Jacobian's runs
        with _Columns(residuals, workers) as columns:
            rough_residual, start, *columns_f = columns.map([rough, initial, *shifted])
        jac = _difference_jacobian(rough_residual, columns_f, steps)
        x = rough + _gauss_newton_step(jac, rough_residual, rough, lower, upper)
        residual = residuals(x)
        runs[0] += 3 + len(shifted)
        improved = residual @ residual <= rough_residual @ rough_residual
        if not (
            improved
            and _below_noise(_gauss_newton_step(jac, residual, x, lower, upper), jac, residual)
        ):
            x, residual, jac = solve(
                whole, *((x, [(x, residual)]) if improved else (rough, [(rough, rough_residual)]))
            )
    # the intervals of the values: d residual / d values = jac to_values^-1
    std, correlation = _covariance(
        jac @ np.linalg.inv(to_values), residual, len(free), int(np.isfinite(measured).sum())
    )
    scale, counts = _channel_scale(measured), np.maximum(np.isfinite(measured).sum(axis=0), 1)
    signal = np.nansum((measured / scale) ** 2, axis=0)
    squares = lambda r: np.sum(r.reshape(measured.shape) ** 2, axis=0)  # noqa: E731
    explained = lambda r: 1.0 - squares(r) / np.where(signal > 0.0, signal, 1.0)  # noqa: E731
    values = to_values @ x
    return FitResult(
        free,
        initial_values,
        values,
        std,
        correlation,
        np.sqrt(squares(start) / counts) * scale,
        np.sqrt(squares(residual) / counts) * scale,
        explained(start),
        explained(residual),
        runs[0],
        with_values(params, free, values),
    )


def _excess_map(free: list[FreeParameter]) -> np.ndarray:
    """(p, p) M with values = M x: identity, but a free mu_s whose mu_k (of the same axle
    or the shared one) is free too is fitted as x = mu_s - mu_k >= 0, so that the solver
    never steps across the schema's mu_s >= mu_k (a wall of rejected parameter sets that
    spoils the Jacobian)."""
    names = [p.name for p in free]
    to_values = np.eye(len(free))
    for row, parameter in enumerate(free):
        partner = (
            parameter.name[: -len("mu_s")] + "mu_k" if parameter.name.endswith("mu_s") else None
        )
        if partner in names:
            to_values[row, names.index(partner)] = 1.0
    return to_values


def _gauss_newton_step(
    jacobian: np.ndarray, residual: np.ndarray, x: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """The Gauss-Newton step from x, min |J d + f|, with a parameter that sits on a bound its step
    would cross held there (the others' steps solved without it), clipped into the bounds."""
    moving = np.ones(len(x), bool)
    pinned_low, pinned_high = (
        x <= lower + AT_BOUND * np.maximum(np.abs(lower), 1.0),
        x >= upper - AT_BOUND * np.maximum(np.abs(upper), 1.0),
    )
    step = np.zeros(len(x))
    for _ in range(len(x)):
        step[:] = 0.0
        step[moving] = np.linalg.lstsq(jacobian[:, moving], -residual, rcond=None)[0]
        outward = moving & ((pinned_low & (step < 0.0)) | (pinned_high & (step > 0.0)))
        if not outward.any():
            break
        moving &= ~outward
    return np.clip(step, lower - x, upper - x)


def _below_noise(step: np.ndarray, jacobian: np.ndarray, residual: np.ndarray) -> bool:
    """Whether the step moves every parameter by less than CONVERGED_STEP of its standard error
    (those the Jacobian does not see: any step)."""
    # masked rows: exactly 0
    std, _ = _covariance(jacobian, residual, len(step), int(np.count_nonzero(residual)))
    return bool(np.all(np.abs(step) <= CONVERGED_STEP * std))


def _difference_points(x: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """The Jacobian's forward differences: steps (p,) of DIFF_STEP relative (backward at an upper
    bound) and the points x + step_i e_i."""
    steps = DIFF_STEP * np.maximum(np.abs(x), 1e-3)
    steps = np.where(x + steps > upper, -steps, steps)
    return steps, [x + step * unit for step, unit in zip(steps, np.eye(len(x)))]


def _difference_jacobian(
    f0: np.ndarray, shifted: list[np.ndarray], steps: np.ndarray
) -> np.ndarray:
    return np.column_stack([(f - f0) / step for f, step in zip(shifted, steps)])


def _channel_scale(measured: np.ndarray) -> np.ndarray:
    """Each channel's measured peak (1 for an all-zero channel): the residuals' divisor."""
    peak = np.nanmax(np.where(np.isfinite(measured), np.abs(measured), 0.0), axis=0)
    return np.where(peak > 0.0, peak, 1.0)


def _residuals(
    params: dict, free: list[FreeParameter], problem: Problem, to_values: np.ndarray
) -> Callable[[np.ndarray], np.ndarray]:
    """x -> the problem's residual vector at the values to_values @ x, each channel divided by its
    measured peak, 0 where a row has no sample of a channel (NaN)."""
    measured = np.asarray(problem.measured, float)
    scale, sampled = _channel_scale(measured), np.isfinite(measured)

    def residuals(x):
        try:
            candidate = with_values(params, free, to_values @ x)
        except ParameterError:
            return np.where(sampled, REJECTED_RESIDUAL, 0.0).ravel()
        return np.where(sampled, (problem.model_forces(candidate) - measured) / scale, 0.0).ravel()

    return residuals


#: Model runs (residual evaluations) of one least_squares at most.
MAX_EVALUATIONS = 100
#: The fit has converged when the next Gauss-Newton step is below this fraction of
#: every standard error.
CONVERGED_STEP = 0.1
#: Relative step of the Jacobian's forward differences.
DIFF_STEP = 1e-4
#: The residual function the forked workers evaluate (set before they fork).
_RESIDUALS: Callable | None = None


def _forked(x):
    return _RESIDUALS(x)


class _Columns:
    """map(points) -> residuals at each, on forked worker processes (in this one if workers <= 1
    or other threads run)."""

    def __init__(self, residuals: Callable, workers: int):
        self.residuals, self.workers, self.pool = residuals, workers, None

    def __enter__(self) -> "_Columns":
        global _RESIDUALS
        # Forked only from a process of one Python thread: a fork copies the locks other threads
        # hold (logging's, an executor's) and a child that needs one waits for ever.
        if (
            self.workers > 1
            and "fork" in multiprocessing.get_all_start_methods()
            and threading.active_count() == 1
        ):
            _RESIDUALS = self.residuals
            self.pool = multiprocessing.get_context("fork").Pool(self.workers)
        return self

    def map(self, points: list[np.ndarray]) -> list[np.ndarray]:
        return (
            self.pool.map(_forked, points)
            if self.pool is not None
            else [self.residuals(x) for x in points]
        )

    def __exit__(self, *exc) -> None:
        global _RESIDUALS
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()
        _RESIDUALS = None


def _covariance(
    jacobian: np.ndarray, residual: np.ndarray, p: int, m: int
) -> tuple[np.ndarray, np.ndarray]:
    """(standard errors (p,), correlation (p, p)) from the Jacobian at the optimum (m residuals
    that are samples), by its SVD: directions it does not see (singular values below 1e-10 of the
    largest, or all zero) get an infinite variance."""
    variance = float(residual @ residual) / max(m - p, 1)
    _, singular, vt = np.linalg.svd(jacobian, full_matrices=False)
    seen = (
        singular > 1e-10 * singular.max()
        if singular.size and singular.max() > 0.0
        else np.zeros(p, bool)
    )
    inverse = np.where(seen, 1.0 / np.where(seen, singular, 1.0) ** 2, np.inf)
    with np.errstate(invalid="ignore"):
        covariance = variance * (vt.T * np.where(np.isinf(inverse), 0.0, inverse)) @ vt
        blind = np.any(np.abs(vt[~seen]) > 1e-6, axis=0) if (~seen).any() else np.zeros(p, bool)
        std = np.where(blind, np.inf, np.sqrt(np.maximum(np.diag(covariance), 0.0)))
        outer = np.outer(std, std)
        correlation = np.where(
            np.isfinite(outer) & (outer > 0.0),
            covariance / np.where(outer > 0, outer, 1.0),
            np.nan,
        )
    np.fill_diagonal(correlation, 1.0)
    return std, correlation


def table_text(result: FitResult, verdicts: list[Verdict]) -> str:
    """The printed table: parameter, start, value, 95 % interval and verdict, with its reason."""
    lines = [f"{'parameter':<22}{'start':>12}{'fitted':>14}   {'95 % interval':<28}verdict"]
    for k, (parameter, verdict) in enumerate(zip(result.free, verdicts)):
        value, half = result.values[k], result.half_width[k]
        interval = (
            f"[{value - half:.6g}, {value + half:.6g}]" if math.isfinite(half) else "unbounded"
        )
        reason = f": {verdict.reason}" if verdict.reason else ""
        lines.append(
            f"{parameter.name:<22}{result.initial[k]:>12.6g}{value:>14.6g}   {interval:<28}"
            f"{verdict.status}{reason}"
        )
    for first, second, rho in result.correlated_pairs():
        lines.append(
            f"warning: {first} and {second} are correlated ({rho:+.3f}): this input hardly tells "
            "them apart (a model error moves both along their ridge)"
        )
    return "\n".join(lines)
