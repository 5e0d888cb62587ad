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
>>> str(series_convergence(np.array([[1.0, 0, 0.5, 0, 0.9]]), np.array([1.0])).status[0])
'diverging'
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..status import Status

__all__ = ["SeriesConvergence", "series_convergence"]


@dataclass(frozen=True, repr=False)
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
        """Plain-dictionary report of one point (for JSON and the CLI)."""
        return {
            "status": str(self.status[index].value),
            "message": self.message[index],
            "order_magnitudes": [float(x) for x in self.magnitudes[index]],
            "rate_per_order": float(self.rate[index]),
            "amplitude_limit_factor": float(self.amplitude_limit[index]),
            "truncation_error": float(self.truncation_error[index]),
            "needed_order": int(self.needed_order[index]),
        }


def series_convergence(magnitudes: np.ndarray, total: np.ndarray, *, tol: float = 1e-6) -> SeriesConvergence:
    """Diagnose truncated series from their per-order magnitudes.

    Parameters
    ----------
    magnitudes
        ``(B, N)`` non-negative magnitudes of the order-1…N contributions.
    total
        ``(B,)`` magnitude of the summed series (the scale of the answer).
    tol
        Relative tolerance on the estimated truncation error.

    Returns
    -------
    SeriesConvergence
    """
    a = np.asarray(magnitudes, dtype=float)
    total = np.asarray(total, dtype=float)
    B, N = a.shape
    cols = np.arange(N)
    scale = np.maximum(total, a.max(axis=1, initial=0.0))
    nz = (a > 1e-300) & (a > 1e-15 * scale[:, None])
    count = nz.sum(axis=1)
    i2 = np.where(nz, cols, -1).max(axis=1, initial=-1)  # index of the last non-zero order (order i2 + 1)
    same = (i2 >= 2) & nz[np.arange(B), np.maximum(i2 - 2, 0)]
    prev = np.where(nz & (cols < i2[:, None]), cols, -1).max(axis=1, initial=-1)
    i1 = np.where(same, i2 - 2, prev)
    ok = (count >= 2) & (i1 >= 0)
    j1, j2 = np.maximum(i1, 0), np.maximum(i2, 0)
    step = np.where(ok, j2 - j1, 1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rho = np.where(ok, (a[np.arange(B), j2] / a[np.arange(B), j1]) ** (1.0 / step), 0.0)
        q = rho**step
        cs = np.cumsum(a, axis=1)
        window = cs[np.arange(B), j2] - cs[np.arange(B), j1]  # orders i1+2 … i2+1 (the last `step` orders)
        tail = np.where(ok & (q < 1), window * q / (1.0 - q), np.inf)
        err = np.where(ok, tail / np.maximum(total, 1e-300), 0.0)
        limit = np.where(ok & (rho > 0), 1.0 / rho, np.inf)
        steps = np.ceil(np.log(tol * (1.0 - q) * np.maximum(total, 1e-300) / window) / np.log(q))
    status = np.empty(B, dtype=object)
    status.fill(Status.CONVERGED)
    needed = np.ones(B, dtype=np.int64)
    rate = np.where(ok, rho, 0.0)
    messages = []
    for b in range(B):
        n1, n2 = int(i1[b]) + 1, int(i2[b]) + 1
        if scale[b] == 0 or count[b] == 0:
            messages.append("zero response")
        elif count[b] == 1 and n2 == 1:
            messages.append("linear response: the first order is exact")
        elif count[b] == 1:
            status[b] = Status.DIVERGING
            rate[b], limit[b], err[b], needed[b] = np.nan, np.nan, np.inf, -1
            messages.append(f"only order {n2} contributes up to order {N}: convergence cannot be judged; "
                            "raise the order")
        elif q[b] >= 1.0:
            status[b] = Status.DIVERGING
            err[b], needed[b] = np.inf, -1
            messages.append(
                f"series diverges: contributions grow by ×{rho[b]:.3g} per order (orders {n1} → {n2}); the input "
                f"would have to shrink by about ×{rho[b]:.3g} for the Volterra series to converge"
            )
        elif err[b] <= tol:
            needed[b] = n2
            messages.append(f"converged: estimated truncation error {err[b]:.2g} (rate {rho[b]:.3g} per order; "
                            f"converges up to about ×{limit[b]:.3g} the input amplitude)")
        else:
            needed[b] = n2 + int(step[b]) * max(int(steps[b]) - 1, 1)
            status[b] = Status.DIVERGING
            messages.append(
                f"partial sums not settled at order {N}: estimated truncation error {err[b]:.2g} > {tol:g} "
                f"(rate {rho[b]:.3g} per order); about order {needed[b]} would be needed"
            )
    return SeriesConvergence(a, rate, limit, err, needed, status, tuple(messages), float(tol))
