"""Convergence diagnostics of truncated Volterra series.

The order-``n`` contribution to an output spectrum scales with the input
amplitude as ``A^n``, so the per-order magnitudes ``a_n`` of a convergent
series decay roughly geometrically, ``a_n ≈ a ρ^n``, and the series stops
converging when the input is scaled by about ``1/ρ``. From the last two
non-zero order ``n2`` and the one before it of the same parity ``n1 = n2 - 2``
(or the previous non-zero order if there is none; the parities differ when
quadratic terms feed the mean and even harmonics) we estimate
``ρ = (a_{n2}/a_{n1})^{1/(n2-n1)}`` and, when ``ρ < 1``, the truncation error
as the geometric tail ``w q/(1 - q)``, ``q = ρ^{n2-n1}``, where ``w`` is the sum
of the contributions of the last ``n2 - n1`` orders.

A point is ``converged`` when that tail, relative to the size of the summed
output, is within the tolerance; otherwise it is ``diverging``: either the
contributions grow (``ρ ≥ 1``) or the partial sums have not settled at the
computed order. A diverging sum is never presented as an answer: the status
and the message travel with every result.

Examples
--------
>>> import numpy as np
>>> c = series_convergence(np.array([[1.0, 0, 1e-4, 0, 1e-8]]), np.array([1.0]), tol=1e-6)
>>> str(c.status[0]), float(np.round(c.rate[0], 6))
('converged', 0.01)
>>> str(series_convergence(np.array([[1.0, 0.0]]), np.array([1.0]), min_order=3).status[0])
'diverging'
>>> str(series_convergence(np.array([[1.0, 0, 0.5, 0, 0.9]]), np.array([1.0])).status[0])
'diverging'
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..status import Status

__all__ = ["SeriesConvergence", "series_convergence"]


@dataclass(frozen=True, repr=False, kw_only=True)
class SeriesConvergence:
    """Convergence of ``B`` truncated series.

    Attributes
    ----------
    magnitudes
        Magnitude of each order's contribution, shape ``(B, N)`` (orders 1…N).
    rate
        Estimated geometric rate ``ρ`` per order, ``(B,)`` (0 when only the
        first order contributes).
    amplitude_limit
        Estimated factor on the input amplitude at which the series stops
        converging, ``1/ρ``, ``(B,)`` (``inf`` for a linear response).
    truncation_error
        Estimated error of the truncated sum relative to its size, ``(B,)``
        (``inf`` when diverging).
    needed_order
        Estimated order at which the tolerance would be met (``-1`` when the
        series diverges), ``(B,)``.
    status
        ``converged`` or ``diverging`` per point (object array).
    message
        One line per point.
    tol
        The relative tolerance used.
    """

    magnitudes: np.ndarray
    rate: np.ndarray
    amplitude_limit: np.ndarray
    truncation_error: np.ndarray
    needed_order: np.ndarray
    status: np.ndarray
    message: tuple[str, ...]
    tol: float

    def __repr__(self) -> str:
        n_conv = int(np.sum(self.status == Status.CONVERGED))
        return f"SeriesConvergence(points={self.rate.size}, converged={n_conv}, tol={self.tol:g})"

    def summary(self, index: int = 0) -> dict:
        """Plain-dictionary report of one point (for JSON and the CLI).

        Parameters
        ----------
        index
            Batch index of the point.
        """
        return {
            "status": str(self.status[index].value),
            "message": self.message[index],
            "order_magnitudes": [float(x) for x in self.magnitudes[index]],
            "rate_per_order": float(self.rate[index]),
            "amplitude_limit_factor": float(self.amplitude_limit[index]),
            "truncation_error": float(self.truncation_error[index]),
            "needed_order": int(self.needed_order[index]),
        }


def _parity_rates(a: np.ndarray, nz: np.ndarray, parity: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per point, for the orders of one parity: rate per order, last magnitude, number of non-zero orders.

    The rate is the larger of the last two same-parity ratios ``(a_n/a_{n-2})^{1/2}`` and
    ``(a_{n-2}/a_{n-4})^{1/2}``: conservative while the decay is not yet geometric (a transient rise
    reads as divergence, never as convergence); 0 where no ratio can be formed.
    """
    B, N = a.shape
    idx = np.arange(parity, N, 2)  # column indices of orders parity+1, parity+3, …
    if idx.size == 0:
        return np.zeros(B), np.zeros(B), np.zeros(B, dtype=np.int64)
    sub, snz = a[:, idx], nz[:, idx]
    cnt = snz.sum(axis=1)
    cols = np.arange(idx.size)
    j2 = np.where(snz, cols, -1).max(axis=1, initial=-1)
    rows = np.arange(B)
    last = np.where(j2 >= 0, sub[rows, np.maximum(j2, 0)], 0.0)
    rate = np.zeros(B)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for back in (1, 2):
            j1, j0 = j2 - back + 1, j2 - back
            okr = (j0 >= 0) & snz[rows, np.maximum(j0, 0)] & snz[rows, np.maximum(j1, 0)]
            r = np.where(okr, (sub[rows, np.maximum(j1, 0)] / sub[rows, np.maximum(j0, 0)]) ** 0.5, 0.0)
            rate = np.maximum(rate, r)
    return rate, last, cnt


def series_convergence(magnitudes: np.ndarray, total: np.ndarray, *, tol: float = 1e-6,
                       min_order: int | None = None) -> SeriesConvergence:
    """Diagnose truncated series from their per-order magnitudes.

    Parameters
    ----------
    magnitudes
        ``(B, N)`` non-negative magnitudes of the order-1…N contributions.
    total
        ``(B,)`` magnitude of the summed series (the scale of the answer).
    tol
        Relative tolerance on the estimated truncation error.
    min_order
        Order below which the series cannot be judged (the largest degree of
        the model's nonlinear terms: a term of degree ``d`` first contributes
        at order ``d``).

    Returns
    -------
    SeriesConvergence

    Notes
    -----
    Odd and even orders are treated as two sequences (quadratic terms feed the
    even harmonics and the mean with their own decay): each gets a rate from
    its last orders, the series' rate is the slower one, and the truncation
    error is the sum of both geometric tails.
    """
    a = np.asarray(magnitudes, dtype=float)
    total = np.asarray(total, dtype=float)
    B, N = a.shape
    est = _estimate(a, total, tol)
    messages = [_judge(est, b, N=N, tol=tol, min_order=min_order) for b in range(B)]
    return SeriesConvergence(magnitudes=a, rate=est.rate, amplitude_limit=est.limit, truncation_error=est.err,
                             needed_order=est.needed, status=est.status, message=tuple(messages), tol=float(tol))


@dataclass(kw_only=True)
class _Estimates:
    """Per-point quantities of :func:`series_convergence`, all ``(B,)``; :func:`_judge` finalises them."""

    scale: np.ndarray  # size of the answer
    count: np.ndarray  # number of non-zero orders
    linear_only: np.ndarray  # only the first order is non-zero
    judged: np.ndarray  # a rate could be formed
    q: np.ndarray  # rate², the ratio of the geometric tail
    steps: np.ndarray  # same-parity steps to the tolerance
    rate: np.ndarray
    limit: np.ndarray
    err: np.ndarray
    needed: np.ndarray
    status: np.ndarray


def _estimate(a: np.ndarray, total: np.ndarray, tol: float) -> _Estimates:
    """Rates, tails and errors of every point from the magnitudes ``(B, N)`` and the totals ``(B,)``."""
    B, N = a.shape
    scale = np.maximum(total, a.max(axis=1, initial=0.0))
    nz = (a > 1e-300) & (a > 1e-15 * scale[:, None])
    count = nz.sum(axis=1)
    rates, lasts, counts = zip(*(_parity_rates(a, nz, p) for p in (0, 1)))  # parity 0: odd orders (1, 3, …)
    rate = np.maximum(rates[0], rates[1])
    judged = (rates[0] > 0) | (rates[1] > 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        q = rate**2
        tail = np.where(judged & (q < 1), (lasts[0] + lasts[1]) * q / (1.0 - q), np.inf)
        err = tail / np.maximum(total, 1e-300)
        limit = np.where(rate > 0, 1.0 / rate, np.inf)
        steps = np.ceil(np.log(tol * (1.0 - q) * np.maximum(total, 1e-300) / (lasts[0] + lasts[1])) / np.log(q))
    status = np.empty(B, dtype=object)
    status.fill(Status.CONVERGED)
    needed = np.full(B, N, dtype=np.int64)
    linear_only = (count == 1) & nz[:, 0]
    return _Estimates(scale=scale, count=count, linear_only=linear_only, judged=judged, q=q, steps=steps,
                      rate=rate, limit=limit, err=err, needed=needed, status=status)


def _judge(est: _Estimates, b: int, *, N: int, tol: float, min_order: int | None) -> str:
    """Set the status (and the special values) of point ``b`` in ``est``; its message."""
    rate, limit, err, needed, status = est.rate, est.limit, est.err, est.needed, est.status
    if min_order is not None and N < min_order and not (est.scale[b] == 0):
        status[b] = Status.DIVERGING
        rate[b], limit[b], err[b], needed[b] = np.nan, np.nan, np.inf, -1
        return (f"order {N} is below the degree {min_order} of the nonlinear terms (they first "
                f"contribute at order {min_order}): convergence cannot be judged; raise the order")
    if est.scale[b] == 0 or est.count[b] == 0:
        err[b], rate[b] = 0.0, 0.0
        return "zero response"
    if est.linear_only[b] and min_order is not None:
        err[b], rate[b], limit[b] = 0.0, 0.0, np.inf
        return f"only the first order contributes up to order {N}: the response is linear here"
    if est.linear_only[b]:
        err[b], rate[b], limit[b] = 0.0, 0.0, np.inf
        return "linear response: the first order is exact"
    if not est.judged[b]:
        status[b] = Status.DIVERGING
        rate[b], limit[b], err[b], needed[b] = np.nan, np.nan, np.inf, -1
        return f"too few non-zero orders up to order {N} to judge convergence; raise the order"
    if est.q[b] >= 1.0:
        status[b] = Status.DIVERGING
        err[b], needed[b] = np.inf, -1
        return (f"series diverges: contributions grow by ×{rate[b]:.3g} per order (last orders up to {N}); the "
                f"input would have to shrink by about ×{rate[b]:.3g} for the Volterra series to converge")
    if err[b] <= tol:
        return (f"converged: estimated truncation error {err[b]:.2g} (rate {rate[b]:.3g} per order; "
                f"converges up to about ×{limit[b]:.3g} the input amplitude)")
    needed[b] = N + 2 * max(int(est.steps[b]) - 1, 1)
    status[b] = Status.DIVERGING
    return (f"partial sums not settled at order {N}: estimated truncation error {err[b]:.2g} > {tol:g} "
            f"(rate {rate[b]:.3g} per order); about order {needed[b]} would be needed")
