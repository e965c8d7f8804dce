"""Small dense strictly convex quadratic programs: the SQP planner's search-direction problem.

minimise 1/2 d^T H d + g^T d subject to N_eq d = b_eq and N_in d >= b_in, with H symmetric
positive definite, solved exactly by the dual active-set method of Goldfarb and Idnani (1983):
start from the minimum on the equalities and add the most violated inequality until none is
left, dropping an active inequality whenever its multiplier would turn negative. Needing no
feasible start, it suits SQP, whose linearised constraints rarely hold at the current step; it
proves a problem infeasible when a violated row can be neither met nor traded for another.

It works on the multipliers u alone: d = H^-1 (N^T u - g), so every row's slack is
N d - b = M u - (b + N H^-1 g) with M = N H^-1 N^T, and each step is a solve with the few
active rows of M. The problems here have a handful of variables and rows, so those solves run
on Python floats (numpy's per-call overhead would be most of their cost), and a guessed
active set (the previous SQP iteration's) usually leaves nothing to add.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass

import numpy as np

from models.arrays import Array

_DEPENDENT = 1e-12       # pivot of a row's curvature, relative to its own: a dependent row


@dataclass(frozen=True)
class QPSolution:
    """The minimiser and its multipliers, H d + g = N^T multipliers (>= 0 for inequalities)."""

    step: Array                 # (n,) the minimiser d
    multipliers: Array          # (m,) one per row of N, equalities first
    active: tuple[int, ...]     # the inequality rows held as equalities at d


def solve_qp(inverse_hessian: Array, linear: Array, normals: Array, rhs: Array, n_eq: int, *,
             guess: tuple[int, ...] = (), tol: float = 1e-12) -> QPSolution | None:
    """Minimise 1/2 d^T H d + g^T d s.t. the first n_eq rows of N d = b hold as equalities and
    the others as N d >= b, given H^-1; None when the constraints are infeasible.

    The method starts from the minimum on the equalities and the inequality rows in guess,
    less those whose multipliers come out negative there. A row counts as met when violated
    by at most tol (1 + |b|), in the rows' own units.
    """
    nh = normals @ inverse_hessian                 # rows n_j^T H^-1
    gram = nh @ normals.T
    target = rhs + nh @ linear
    dual = _DualActiveSet(gram, target, n_eq, len(linear))
    start = dual.start([*range(n_eq), *guess])
    if start is None and guess:
        start = dual.start(list(range(n_eq)))
    if start is None:
        return None
    active, u = start
    met_at = target - tol * (1.0 + np.abs(rhs))   # slack M u - target counts from -allowance
    for _ in range(10 * (len(linear) + len(rhs)) + 10):
        slack = gram.take(active, 1) @ np.array(u) - met_at   # take: no fancy-index overhead
        slack.put(active, np.inf)                  # the equalities and the active rows
        p = int(slack.argmin()) if len(slack) else 0
        if not len(slack) or slack[p] >= 0.0:
            multipliers = np.zeros(len(rhs))
            multipliers.put(active, u)
            return QPSolution(multipliers @ nh - inverse_hessian @ linear, multipliers,
                              tuple(active[n_eq:]))
        if not dual.add(p, active, u):
            return None
    return None


class _DualActiveSet:
    """Goldfarb-Idnani steps on the multipliers, from M = N H^-1 N^T and b + N H^-1 g, with
    the Cholesky factor of M on the active rows kept up to date (rows of a lower triangle)."""

    def __init__(self, gram: Array, target: Array, n_eq: int, n: int) -> None:
        """gram stays an array: a step reads only the few rows it needs (as lists), whereas
        converting all of M, mostly the box rows, cost more than the rest of a solve."""
        self.gram, self.target = gram, target.tolist()
        self.n_eq, self.n = n_eq, n
        self.low: list[list[float]] = []

    def _factor(self, active: list[int]) -> bool:
        """Factor M on active afresh; False if its rows are (nearly) dependent."""
        if len(active) > self.n:
            return False
        low = _cholesky(self.gram.take(active, 0).take(active, 1).tolist())
        self.low = low or []
        return low is not None

    def start(self, active: list[int]) -> tuple[list[int], list[float]] | None:
        """Active rows and multipliers of the minimum on active, less the inequality rows
        whose multipliers are negative there, one at a time; None if the rows are dependent."""
        while True:
            if not self._factor(active):
                return None
            u = _back(self.low, _forward(self.low, [self.target[i] for i in active]))
            inequality_u = u[self.n_eq:]
            if not inequality_u or min(inequality_u) >= 0.0:
                return active, u
            del active[self.n_eq + inequality_u.index(min(inequality_u))]

    def add(self, p: int, active: list[int], u: list[float]) -> bool:
        """Make row p active (Goldfarb-Idnani step 2), dropping inequalities as it must;
        active and u are updated in place. False if row p cannot be met."""
        row_p = self.gram[p].tolist()
        u_p = 0.0
        while True:
            y = [row_p[i] for i in active]
            projected = _forward(self.low, y)           # L^-1 M_Ap
            r = _back(self.low, projected)              # M_AA^-1 M_Ap
            curvature = row_p[p] - _dot(projected, projected)
            slack_p = _dot(y, u) + row_p[p] * u_p - self.target[p]
            t_drop, k = math.inf, -1
            for j in range(self.n_eq, len(active)):
                if r[j] > 0.0 and u[j] / r[j] < t_drop:
                    t_drop, k = u[j] / r[j], j
            dependent = curvature <= _DEPENDENT * row_p[p]
            t_full = math.inf if dependent else -slack_p / curvature
            t = min(t_drop, t_full)
            if t == math.inf:
                return False
            u[:] = [a - t * b for a, b in zip(u, r, strict=True)]
            u_p += t
            if t_full <= t_drop:
                active.append(p)
                u.append(u_p)
                self.low.append([*projected, math.sqrt(curvature)])
                return True
            del active[k], u[k]
            self._factor(active)


def _dot(a: list[float], b: list[float]) -> float:
    """sum a_i b_i over the shorter of a and b."""
    return sum(map(operator.mul, a, b))


def _cholesky(a: list[list[float]]) -> list[list[float]] | None:
    """Rows of the lower Cholesky factor of a small symmetric positive definite a; None when
    a pivot falls to _DEPENDENT of its diagonal entry (dependent rows)."""
    low: list[list[float]] = []
    for i, row in enumerate(a):
        li: list[float] = []
        for j in range(i):
            li.append((row[j] - _dot(li, low[j])) / low[j][j])   # _dot stops at len(li) = j
        pivot = row[i] - _dot(li, li)
        if pivot <= _DEPENDENT * row[i]:
            return None
        li.append(math.sqrt(pivot))
        low.append(li)
    return low


def _forward(low: list[list[float]], b: list[float]) -> list[float]:
    """L^-1 b for the lower triangle L stored by rows."""
    x: list[float] = []
    for li, bi in zip(low, b, strict=True):
        x.append((bi - _dot(li, x)) / li[-1])
    return x


def _back(low: list[list[float]], b: list[float]) -> list[float]:
    """L^-T b for the lower triangle L stored by rows."""
    x = list(b)
    for i in reversed(range(len(x))):
        x[i] /= low[i][i]
        for m in range(i):
            x[m] -= low[i][m] * x[i]
    return x
