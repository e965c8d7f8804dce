"""Fits of the spring model to measured data, with 95 % confidence intervals.

The model is models.vsa.load_torque with both springs the same element of the installed
family and its parameters free (four-bar: torsion rate, crank and rocker ratios; sinh:
torque scale and rate, the travel kept nominal), plus one nuisance parameter of the test:

- `fit_sweeps`, torque-deformation sweeps: the link damping c_d, residuals the filtered link
  balance of procedures.vsa.dynamics, L(load_torque(th1, th2, q)) + c_d L(q') - (L(G) -
  J L(q'')), taken every `stride` samples (about one filter width apart, so that neighbouring
  residuals are nearly independent);
- `fit_clamped`, the clamp test's torque ramp (static, link clamped, one preset): only the
  element's torque scale is free with it (one preset's ramp cannot tell the four-bar's crank
  and rocker ratios from its torsion rate: the shape comes from a sweeps fit), and the angle
  q_c at which the clamp holds the link, residuals -load_torque(th1, th2, q_c) - T with T
  the clamp sensor. Near the toggle the stiffness depends steeply on where the springs sit,
  so q_c, some 10 urad, matters.

Both are solved by scipy.optimize.least_squares from a given element (nominal, or an earlier
fit). The covariance is s^2 (J^T J)^-1 at the solution (s^2 the residual variance) times the
residuals' serial-correlation inflation (models.fits.correlation_inflation: smooth, filtered
residuals and a systematic misfit count as fewer independent samples, and the degrees of
freedom shrink with them), plus, on the parameter that scales the torque, the relative
uncertainty of the torque reference itself (the described test load's gravity moment for the
sweeps, the clamp sensor's calibration for the clamp ramp): a type B term no scatter shows.
The intervals are +/- t(0.975, dof) standard errors.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from models import vsa
from models.fits import correlation_inflation, student_t95
from models.springs import FourBarSpring, SinhSpring, SpringElement
from procedures.vsa.dynamics import FilteredSweep, GaussianFilter

PARAMETERS = {
    "four_bar": ("torsion_rate_nm_per_rad", "crank_ratio", "rocker_ratio"),
    "sinh": ("torque_scale_nm", "rate_per_rad"),
}
"""Fitted spring parameters of each family, named as in [plant.four_bar] / [plant.sinh]."""
SCALE = {"four_bar": "torsion_rate_nm_per_rad", "sinh": "torque_scale_nm"}
"""The parameter of each family that scales its torque."""
_BOUNDS = {
    "four_bar": ((1e-4, 0.02, 0.005), (100.0, 0.995, 0.99)),
    "sinh": ((1e-6, 1.0), (100.0, 1e5)),
}
_PENALTY_NM = 1e3  # residual of a sample outside the trial element's travel


@dataclass(frozen=True)
class SpringModelFit:
    """Fitted parameters (units in their names): the spring's, then the test's nuisance one.

    values, stderr, ci95_low, ci95_high, start: by `names`; covariance (rows and columns by
    `names`); t95 the Student factor of the intervals; residual_rms_nm; samples, dof, the
    correlation inflation and the torque reference's uncertainty; nfev, status and message
    from least_squares.
    """

    spring_kind: str
    names: tuple[str, ...]
    values: tuple[float, ...]
    stderr: tuple[float, ...]
    covariance: tuple[tuple[float, ...], ...]
    t95: float
    ci95_low: tuple[float, ...]
    ci95_high: tuple[float, ...]
    start: tuple[float, ...]
    residual_rms_nm: float
    samples: int
    dof: int
    inflation: float
    """Variance inflation for serially correlated residuals (models.fits)."""
    scale_uncertainty: float
    """Relative standard uncertainty of the torque reference, added to the torque scale."""
    nfev: int
    status: int
    message: str

    def value(self, name: str) -> float:
        """The fitted value of parameter `name`."""
        return self.values[self.names.index(name)]

    def model(self, nominal: vsa.VsaParams,
              values: Sequence[float] | NDArray[np.float64] | None = None) -> vsa.VsaParams:
        """The nominal actuator with the fitted springs (or those of `values`, by `names`)."""
        count = len(PARAMETERS[self.spring_kind])
        chosen = self.values if values is None else values
        spring = make_spring(self.spring_kind, np.array(chosen[:count]), nominal.spring1)
        return replace(nominal, spring1=spring, spring2=spring)

    def propagate(self, nominal: vsa.VsaParams,
                  quantity: Callable[[vsa.VsaParams, float], float]
                  ) -> tuple[float, tuple[float, float]]:
        """quantity(fitted actuator, nuisance value) and its 95 % interval (low, high) (delta
        method, central differences of 1e-4 relative, over every fitted parameter)."""
        x = np.array(self.values)

        def at(values: np.ndarray) -> float:
            return quantity(self.model(nominal, values), float(values[-1]))

        gradient = np.zeros_like(x)
        for i in range(x.size):
            h = 1e-4 * max(abs(x[i]), 1e-9)
            up, down = x.copy(), x.copy()
            up[i] += h
            down[i] -= h
            gradient[i] = (at(up) - at(down)) / (2.0 * h)
        variance = float(gradient @ np.array(self.covariance) @ gradient)
        value, half = at(x), self.t95 * math.sqrt(max(variance, 0.0))
        return value, (value - half, value + half)


def make_spring(kind: str, values: np.ndarray, nominal: SpringElement) -> SpringElement:
    """Element of family `kind` with the parameters `values` (PARAMETERS order)."""
    if kind == "four_bar":
        return FourBarSpring(*(float(v) for v in values))
    if not isinstance(nominal, SinhSpring):
        raise ValueError("a sinh fit needs the nominal sinh element for its travel")
    return SinhSpring(float(values[0]), float(values[1]), nominal.max_deflection_rad)


def _fit(kind: str, nominal: vsa.VsaParams, nuisance: tuple[str, float, float, float],
         torque: Callable[[vsa.VsaParams, float], np.ndarray], measured: np.ndarray,
         scale_uncertainty: float, free: tuple[str, ...] | None = None) -> SpringModelFit:
    """Least squares of torque(model, nuisance) - measured over the spring parameters `free`
    (default: all of the family's; the others stay those of `nominal`, from which the free
    ones start too) and the nuisance parameter (name, start, low, high); the torque scale's
    relative standard uncertainty `scale_uncertainty` is added to its variance."""
    name, start_n, low_n, high_n = nuisance
    spring_names = PARAMETERS[kind]
    free = spring_names if free is None else free
    index = [spring_names.index(n) for n in free]
    full0 = np.array([*(float(getattr(nominal.spring1, n)) for n in spring_names), start_n])
    low, high = (np.array([bounds[i] for i in index]) for bounds in _BOUNDS[kind])

    def full(x: np.ndarray) -> np.ndarray:
        values = full0.copy()
        values[index] = x[:-1]
        values[-1] = x[-1]
        return values

    def residuals(x: np.ndarray) -> np.ndarray:
        values = full(x)
        try:
            spring = make_spring(kind, values[:-1], nominal.spring1)
        except ValueError:
            return np.full(measured.shape, _PENALTY_NM)
        model = replace(nominal, spring1=spring, spring2=spring)
        with np.errstate(invalid="ignore", over="ignore"):
            value = torque(model, float(values[-1]))
        return np.nan_to_num(value - measured, nan=_PENALTY_NM, posinf=_PENALTY_NM,
                             neginf=-_PENALTY_NM)

    from scipy.optimize import least_squares  # here: `bench show` imports this module

    x0 = np.array([*full0[index], start_n])
    solution = least_squares(residuals, x0, bounds=((*low, low_n), (*high, high_n)),
                             x_scale="jac", xtol=1e-12, ftol=1e-12)
    inflation = correlation_inflation(solution.fun)
    variance = inflation * float(solution.fun @ solution.fun) / max(1, measured.size - x0.size)
    dof = max(1, round((measured.size - x0.size) / inflation))
    fitted = [*index, len(spring_names)]  # rows of the free parameters in `names` order
    covariance = np.zeros((full0.size, full0.size))
    try:
        covariance[np.ix_(fitted, fitted)] = variance * np.linalg.inv(
            solution.jac.T @ solution.jac)
    except np.linalg.LinAlgError:
        covariance[np.ix_(fitted, fitted)] = math.nan
    x = full(solution.x)
    scale = spring_names.index(SCALE[kind])
    covariance[scale, scale] += (scale_uncertainty * x[scale]) ** 2
    stderr = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    t95 = student_t95(dof)
    half = t95 * stderr
    return SpringModelFit(
        spring_kind=kind, names=(*spring_names, name), values=tuple(x.tolist()),
        stderr=tuple(stderr.tolist()),
        covariance=tuple(tuple(row) for row in covariance.tolist()), t95=t95,
        ci95_low=tuple((x - half).tolist()), ci95_high=tuple((x + half).tolist()),
        start=tuple(full0.tolist()), residual_rms_nm=math.sqrt(float(np.mean(solution.fun**2))),
        samples=int(measured.size), dof=dof, inflation=inflation,
        scale_uncertainty=scale_uncertainty, nfev=int(solution.nfev),
        status=int(solution.status), message=str(solution.message))


def fit_sweeps(sweeps: Sequence[FilteredSweep], filt: GaussianFilter, nominal: vsa.VsaParams,
               kind: str, stride: int, load_uncertainty: float) -> SpringModelFit:
    """Fit the spring family `kind` and the link damping to the sweeps (module docstring);
    `load_uncertainty` is the relative standard uncertainty of the known load torque."""
    known = np.concatenate([s.known_torque_nm[::stride] for s in sweeps])
    rate = np.concatenate([s.link_rate_rad_s[::stride] for s in sweeps])

    def torque(model: vsa.VsaParams, damping: float) -> np.ndarray:
        return np.concatenate([
            filt.smooth(vsa.load_torque(model, s.th1_rad, s.th2_rad, s.link_rad))[::stride]
            for s in sweeps]) + damping * rate

    return _fit(kind, nominal, ("link_damping_nm_s_per_rad", 0.1, 0.0, 100.0), torque, known,
                load_uncertainty)


def fit_clamped(th1_rad: np.ndarray, th2_rad: np.ndarray, sensor_nm: np.ndarray,
                start: vsa.VsaParams, kind: str, sensor_uncertainty: float) -> SpringModelFit:
    """Fit the scale of the spring family `kind` (SCALE) and the clamped link angle to a
    clamp ramp: motor angles (rad, after the stage) and the clamp sensor's torque (N m)
    (module docstring); the element's shape stays that of `start`; `sensor_uncertainty` is the
    sensor's relative standard calibration uncertainty."""
    def torque(model: vsa.VsaParams, clamp_rad: float) -> np.ndarray:
        return -vsa.load_torque(model, th1_rad, th2_rad, clamp_rad)

    return _fit(kind, start, ("clamp_angle_rad", 0.0, -0.1, 0.1), torque, sensor_nm,
                sensor_uncertainty, free=(SCALE[kind],))
