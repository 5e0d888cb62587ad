"""Pseudo-arclength continuation of harmonic-balance solutions, with stability and special points.

A branch of periodic orbits is followed in one parameter ``λ`` — the
excitation's ``frequency`` or ``amplitude``, or any named model parameter —
through folds, in both directions from a start point. The unknowns are the
real harmonic coefficients ``x`` (fixed ``H``) and ``λ``; each step predicts
along the unit tangent and corrects with Newton's method on the harmonic
balance residual bordered by the arclength condition ``t·(y − y_pred) = 0``
(``y = (x/x_s, λ/λ_s)``, scaled so that the parameter span is 1). The step
adapts to the corrector's iteration count and is halved when the corrector
fails or the tangent turns by more than ``max_turn``.

Many branches (one per parameter set of a batch) are continued together:
every corrector iteration evaluates all active branches in one compiled,
parallel pass (:func:`~._kernels.hb_residual_batch`) and solves their bordered
systems in one batched LAPACK call.

Along the branch:

* **stability** from the Floquet multipliers of every point (the monodromy
  matrix of the harmonic-balance strategy);
* **folds** (limit points) where the tangent's parameter component changes sign;
* **branch points** where the determinant of the bordered Jacobian changes
  sign (a real multiplier through +1 without a fold: symmetry breaking);
* **period doubling** where a real multiplier passes through −1
  (``Π(1 + μ)`` changes sign);
* **Neimark–Sacker** points where a complex pair of multipliers leaves or
  enters the unit circle.

Each special point is located by bisection along the arclength between the
two points that bracket it (every trial point is a converged corrector
solution). :func:`switch_branch` leaves a branch point along the second
null direction of the Jacobian onto the bifurcated branch.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._threads import kernel_threads
from ..compute import Compute, cluster, run_tasks
from ..errors import ExcitationError, ModelError, SolverOptionError
from ..excitation.signals import Excitation, InputSpectrum
from ..model.numeric import NumericSystem
from ..model.system import PolynomialSystem
from ..status import Status
from . import _codes as codes
from ._backend import compiled
from .evaluate import output_harmonics
from .forcing import forcing_coefficients
from .harmonic_balance import MIN_FLOQUET_STEPS, HarmonicBalance
from .harmonics import aliasing_free_samples, complex_to_real, fourier_tables, real_to_complex

__all__ = ["Continuation", "Branch", "SpecialPoint", "continue_branch", "continue_branches", "switch_branch"]

SPECIAL_KINDS = ("fold", "branch-point", "period-doubling", "neimark-sacker")
_EXCITATION_PARAMETERS = ("frequency", "amplitude")
#: residual evaluations whose batch size × unknowns is below this run on the calling thread (waking the pool
#: costs more than a few dozen small points)
_THREADED_WORK = 20000

# --- the polynomial representation of the kernel's arrays in λ (``_Family.fit``)
#: powers of λ fitted: five, λ^-2 … λ^2 for the frequency (forcing coefficients that scale as ω^±2, e.g. a
#: base displacement's inertial force), λ^0 … λ^4 otherwise (a parameter that enters squared, cubed …)
_FIT_TERMS = 5
#: lowest power of λ fitted for the frequency
_FIT_FREQUENCY_POWER = -2
#: Chebyshev nodes the arrays are evaluated at: the fitted ones plus two that check the fit
_FIT_NODES = _FIT_TERMS + 2
#: node order: five fitted (spread over the span), then the two checked
_FIT_ORDER = (0, 2, 3, 4, 6, 1, 5)
#: the fit is used where it reproduces the checked nodes to this fraction of the arrays' size (rounding of
#: exact polynomials stays orders of magnitude below; a rational dependence misses it by far)
_FIT_TOL = 1e-11

# --- the Python corrector (the compiled ``hb_correct``/``hb_march`` use the same gap and growth bounds)
#: relative step of the central difference for ``∂R/∂λ`` in the Python corrector (about the cube root of
#: the rounding error: the difference's truncation and rounding errors balance)
_DIFF_STEP = 1e-6
#: the arclength condition ``c·y = g`` counts as met below this (scaled units: y is of order one)
_GAP_TOL = 1e-12
#: a corrector iteration whose residual grows by more than this factor is diverging: the step is rejected
_DIVERGED_GROWTH = 1e3

# --- the step control of the Python march (the compiled ``hb_march`` uses the same values)
#: step growth after a corrector of at most 2 iterations, at most 4, and shrinking after 7 or more (a
#: corrector that needs many iterations is near its radius of convergence)
_FAST_ITER, _GROW_FAST = 2, 1.6
_MEDIUM_ITER, _GROW_MEDIUM = 4, 1.25
_SLOW_ITER, _SHRINK_SLOW = 7, 0.7
#: step cut after a rejected step (halving: the predictor's error falls about fourfold)
_SHRINK_REJECTED = 0.5

# --- special points
#: a multiplier is complex (a Neimark–Sacker candidate) where its imaginary part exceeds this fraction of
#: its modulus (real multipliers carry rounding noise in their imaginary parts)
_COMPLEX_TOL = 1e-7
#: bisection steps at most per special point (halving the bracket from order one to below 1e-24)
_LOCATE_MAX_BISECTIONS = 80
#: a branch point is bracketed no tighter than this (scaled arclength): next to it the corrector is singular
#: in the direction of the other branch, and rounding there would be amplified onto it
_BRANCH_POINT_BRACKET = 1e-9

# --- branch switching (``switch_branch``)
#: first step onto the bifurcated branch, as a fraction of the orbit's own scaled size (the bifurcated branch
#: bends away quadratically: a small step stays on it)
_SWITCH_STEP_FRACTION = 0.02
#: tries of the first step, each a quarter of the one before, before no second branch is reported
_SWITCH_TRIES, _SWITCH_SHRINK = 6, 0.25

#: a lower bound for scales that divide (a zero orbit or array must not divide by zero)
_TINY = 1e-300


@dataclass(frozen=True, kw_only=True)
class Continuation:
    """Options of the arclength continuation (every field validated on construction).

    Parameters
    ----------
    harmonics
        Harmonics ``H`` of the solution along the branch (fixed).
    step
        First arclength step, in scaled units (the parameter span is 1, the
        harmonics are scaled by the start solution's largest coefficient).
    min_step, max_step
        Bounds of the adaptive step; a branch whose step falls below
        ``min_step`` ends with status ``failed``.
    max_points
        Points per direction of a branch.
    tol
        Corrector tolerance on the max-norm of the residual relative to the
        max-norm of the forcing coefficients.
    max_iter
        Corrector iterations per step.
    max_turn
        Largest angle (rad) between successive tangents; a larger turn is
        rejected and the step halved (keeps the predictor on its branch).
    direction
        ``"both"`` (default when the start lies inside the span),
        ``"forward"`` (increasing parameter) or ``"backward"``.
    stability
        Floquet multipliers at every point.
    floquet_steps
        RK4 steps per period for the monodromy matrix (default 128).
    stability_tol
        A point is unstable when its largest multiplier exceeds ``1 + stability_tol``.
    special_points
        Detect and locate folds, branch points, period doubling and
        Neimark–Sacker points.
    locate_tol
        Bisection stops when the bracket is below this arclength (scaled units).
    """

    harmonics: int = 7
    step: float = 0.01
    min_step: float = 1e-7
    max_step: float = 0.05
    max_points: int = 5000
    tol: float = 1e-10
    max_iter: int = 10
    max_turn: float = 0.3
    direction: Literal["both", "forward", "backward"] | None = None
    stability: bool = True
    floquet_steps: int | None = None
    stability_tol: float = 1e-6
    special_points: bool = True
    locate_tol: float = 1e-11

    def __post_init__(self) -> None:
        for f in ("harmonics", "max_points", "max_iter"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise SolverOptionError(f"{f} must be a positive integer, got {v!r}")
        for f in ("step", "min_step", "max_step", "max_turn", "locate_tol"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise SolverOptionError(f"{f} must be a positive number, got {v!r}")
        if not self.min_step <= self.step <= self.max_step:
            raise SolverOptionError(
                f"step bounds must satisfy min_step ≤ step ≤ max_step, got {self.min_step:g}, {self.step:g}, "
                f"{self.max_step:g}"
            )
        for f in ("tol", "stability_tol"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < 1:
                raise SolverOptionError(f"{f} must be in (0, 1), got {v!r}")
        if self.direction not in (None, "both", "forward", "backward"):
            raise SolverOptionError(f"direction must be 'both', 'forward' or 'backward', got {self.direction!r}")
        for f in ("stability", "special_points"):
            if not isinstance(getattr(self, f), bool):
                raise SolverOptionError(f"{f} must be true or false, got {getattr(self, f)!r}")
        if self.floquet_steps is not None and (
                isinstance(self.floquet_steps, bool) or not isinstance(self.floquet_steps, int)
                or self.floquet_steps < MIN_FLOQUET_STEPS):
            raise SolverOptionError(
                f"floquet_steps must be an integer ≥ {MIN_FLOQUET_STEPS}, got {self.floquet_steps!r}")


@dataclass(frozen=True, kw_only=True)
class SpecialPoint:
    """A located special point of a branch.

    Attributes
    ----------
    kind
        ``"fold"``, ``"branch-point"``, ``"period-doubling"`` or ``"neimark-sacker"``.
    index
        The branch's points ``index`` and ``index + 1`` bracket it.
    parameter
        Parameter value at the point.
    dof_harmonics
        Complex dof harmonics of the orbit there, shape ``(n, H+1)``.
    multipliers
        Floquet multipliers there, shape ``(2n,)`` (NaN when stability is off).
    message
        What was found and how precisely it was located.
    """

    kind: str
    index: int
    parameter: float
    dof_harmonics: np.ndarray
    multipliers: np.ndarray
    message: str
    _y: np.ndarray = field(repr=False, compare=False, default=None)
    _tangent: np.ndarray = field(repr=False, compare=False, default=None)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (the parameter, the kind, the first-harmonic amplitude of every dof)."""
        return {
            "kind": self.kind,
            "index": self.index,
            "parameter": self.parameter,
            "dof_amplitude": [float(2.0 * abs(q)) for q in self.dof_harmonics[:, 1]],
            "max_multiplier": _finite_or_none(float(np.max(np.abs(self.multipliers)))),
            "message": self.message,
        }


def _finite_or_none(v: float) -> float | None:
    return v if math.isfinite(v) else None


@dataclass(frozen=True, kw_only=True)
class Branch:
    """One continued branch of periodic orbits, ordered along its arclength.

    Attributes
    ----------
    system, excitation
        The model and the excitation (its continued field, if any, holds the start value).
    parameter
        Name of the continued parameter.
    values
        Parameter value at every point, shape ``(P,)``.
    dof_harmonics
        Complex dof harmonics, shape ``(P, n, H+1)``.
    output_harmonics
        Output name → complex harmonics, shape ``(P, H+1)``.
    status
        Per point: ``converged`` (a stable orbit, or stability not checked) or ``unstable``.
    message
        Per point.
    stable
        Per point, ``True`` where every Floquet multiplier lies inside the unit circle.
    floquet_multipliers
        Shape ``(P, 2n)`` (NaN when stability is off).
    arclength
        Scaled arclength from the branch's first point, shape ``(P,)``.
    special_points
        The located special points, in arclength order.
    end_status, end_message
        How the continuation ended at each end (``converged``: the span's end was
        reached or ``max_points`` used; ``failed``: the step fell below ``min_step``).
    fixed
        The other parameters' values of this branch.
    """

    system: PolynomialSystem
    excitation: Excitation
    parameter: str
    values: np.ndarray
    dof_harmonics: np.ndarray
    output_harmonics: dict[str, np.ndarray]
    status: tuple[Status, ...]
    message: tuple[str, ...]
    stable: np.ndarray
    floquet_multipliers: np.ndarray
    arclength: np.ndarray
    special_points: tuple[SpecialPoint, ...]
    end_status: tuple[Status, Status]
    end_message: tuple[str, str]
    fixed: dict[str, float]
    options: Continuation
    _y: np.ndarray = field(repr=False, compare=False, default=None)
    _tangent: np.ndarray = field(repr=False, compare=False, default=None)
    _scales: tuple[np.ndarray, float, float] = field(repr=False, compare=False, default=None)

    def __len__(self) -> int:
        return int(self.values.size)

    @property
    def harmonics(self) -> int:
        """The branch's ``H``."""
        return self.dof_harmonics.shape[-1] - 1

    @property
    def output_names(self) -> tuple[str, ...]:
        """Outputs computed along the branch."""
        return tuple(self.output_harmonics)

    def _output(self, output: str | None) -> np.ndarray:
        if output is None:
            output = self.output_names[0]
        if output not in self.output_harmonics:
            raise ModelError(
                f"output '{output}' was not computed along the branch (outputs: {', '.join(self.output_names)})"
            )
        return self.output_harmonics[output]

    def amplitude(self, output: str | None = None, harmonic: int = 1) -> np.ndarray:
        """Amplitude of harmonic ``harmonic`` of ``output`` (default: the first output), shape ``(P,)``.

        Parameters
        ----------
        output
            Output name.
        harmonic
            ``k ≥ 1`` (amplitude ``2|Y_k|``) or 0 (the mean).
        """
        Y = self._output(output)
        if isinstance(harmonic, bool) or not isinstance(harmonic, (int, np.integer)) or not 0 <= harmonic <= self.harmonics:
            raise SolverOptionError(f"harmonic must be an integer in 0…{self.harmonics}, got {harmonic!r}")
        return np.abs(Y[:, harmonic]) * (1.0 if harmonic == 0 else 2.0)

    def special(self, kind: str) -> tuple[SpecialPoint, ...]:
        """The special points of one kind.

        Parameters
        ----------
        kind
            One of ``fold``, ``branch-point``, ``period-doubling``, ``neimark-sacker``.
        """
        if kind not in SPECIAL_KINDS:
            raise SolverOptionError(f"unknown special point kind {kind!r} (kinds: {', '.join(SPECIAL_KINDS)})")
        return tuple(p for p in self.special_points if p.kind == kind)

    def to_xarray(self) -> Any:
        """The branch as an :class:`xarray.Dataset` with dimension ``point`` (and ``harmonic``, ``dof``)."""
        import xarray as xr

        H = self.harmonics
        n = self.dof_harmonics.shape[1]
        coords = {"point": np.arange(len(self)), "harmonic": np.arange(H + 1), "dof": list(self.system.dofs),
                  "multiplier": np.arange(2 * n)}
        data: dict[str, Any] = {name: (("point", "harmonic"), Y) for name, Y in self.output_harmonics.items()}
        data["dof_harmonics"] = (("point", "dof", "harmonic"), self.dof_harmonics)
        data[self.parameter] = ("point", self.values)
        data["arclength"] = ("point", self.arclength)
        data["status"] = ("point", np.array([s.value for s in self.status]))
        data["message"] = ("point", np.array(self.message))
        data["stable"] = ("point", self.stable.astype(np.int8))
        data["floquet_multipliers"] = (("point", "multiplier"), self.floquet_multipliers)
        sp = self.special_points
        attrs = {
            "model": self.system.name,
            "parameter": self.parameter,
            "harmonics": H,
            "special_points": json.dumps([p.to_dict() for p in sp]),
            "end_status": json.dumps([s.value for s in self.end_status]),
            "end_message": json.dumps(list(self.end_message)),
            "fixed": json.dumps(self.fixed),
        }
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def to_dict(self, *, output: str | None = None) -> dict[str, Any]:
        """A JSON-ready summary: parameter values, first-harmonic amplitude of ``output``, stability, special points.

        Parameters
        ----------
        output
            Output whose amplitude is listed (default: the first output).
        """
        name = output or self.output_names[0]
        amp = self.amplitude(name)
        return {
            "parameter": self.parameter,
            "fixed": self.fixed,
            "harmonics": self.harmonics,
            "points": len(self),
            "output": name,
            "values": [float(v) for v in self.values],
            "amplitude": [_finite_or_none(float(a)) for a in amp],
            "stable": [bool(s) for s in self.stable],
            "status": [s.value for s in self.status],
            "special_points": [p.to_dict() for p in self.special_points],
            "end_status": [s.value for s in self.end_status],
            "end_message": list(self.end_message),
        }

    def write(self, path: str | Path) -> Path:
        """Write the branch as NetCDF (``.nc``) or JSON (``.json``), atomically.

        Parameters
        ----------
        path
            Target file; its suffix chooses the format.
        """
        from .sweep import write_netcdf

        p = Path(path)
        if p.suffix == ".json":
            tmp = p.with_name(p.name + ".tmp")
            tmp.write_text(json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")
            tmp.replace(p)
            return p
        if p.suffix != ".nc":
            raise SolverOptionError(f"branch output {str(p)!r}: use a .nc or .json file name")
        return write_netcdf(self.to_xarray(), p)

    def plot(self, output: str | None = None, *, harmonic: int = 1, ax: Any = None, label: str | None = None) -> Any:
        """Amplitude against the parameter: stable solid, unstable dashed, special points marked.

        Parameters
        ----------
        output
            Output plotted (default: the first output).
        harmonic
            Harmonic whose amplitude is plotted.
        ax
            Matplotlib axes (default: a new figure).
        label
            Legend label of the branch.

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 4))
        amp = self.amplitude(output, harmonic)
        lam = self.values
        color = None
        # consecutive runs of equal stability, each drawn including the next point so the line is unbroken
        change = np.flatnonzero(np.diff(self.stable.astype(int))) + 1
        starts = np.concatenate([[0], change])
        ends = np.concatenate([change, [len(self)]])
        for i, (a, b) in enumerate(zip(starts, ends)):
            seg = slice(a, min(b + 1, len(self)))
            style = "-" if self.stable[a] else "--"
            (line,) = ax.plot(lam[seg], amp[seg], style, color=color,
                              label=label if i == 0 else None)
            color = line.get_color()
        markers = {"fold": "o", "branch-point": "s", "period-doubling": "D", "neimark-sacker": "^"}
        for kind, m in markers.items():
            pts = self.special(kind)
            if pts:
                y = [self._special_amplitude(p, output, harmonic) for p in pts]
                ax.plot([p.parameter for p in pts], y, m, mfc="none", color="k", label=kind)
        ax.set_xlabel(self.parameter)
        ax.set_ylabel(f"amplitude of {output or self.output_names[0]} (harmonic {harmonic})")
        ax.legend(loc="best", fontsize="small")
        return ax

    def _special_amplitude(self, p: SpecialPoint, output: str | None, harmonic: int) -> float:
        """Amplitude at a special point, interpolated between its bracketing points along the arclength."""
        amp = self.amplitude(output, harmonic)
        i = p.index
        j = min(i + 1, len(self) - 1)
        if j == i or self.values[j] == self.values[i]:
            return float(amp[i])
        # the special point's dof amplitude places it between the two points
        q = np.abs(self.dof_harmonics[[i, j], :, harmonic]).sum(axis=1)
        qs = np.abs(p.dof_harmonics[:, harmonic]).sum()
        f = 0.5 if q[1] == q[0] else float(np.clip((qs - q[0]) / (q[1] - q[0]), 0.0, 1.0))
        return float(amp[i] + f * (amp[j] - amp[i]))

    def __repr__(self) -> str:
        kinds = ", ".join(f"{p.kind} at {p.parameter:.6g}" for p in self.special_points) or "none"
        lo, hi = (float(self.values.min()), float(self.values.max())) if len(self) else (math.nan, math.nan)
        return (
            f"Branch({self.parameter} ∈ [{lo:.6g}, {hi:.6g}], {len(self)} points, "
            f"{int(self.stable.sum())} stable, H={self.harmonics}, special points: {kinds})"
        )


# ----------------------------------------------------------------------------------------------------------------
# the problem family: residuals of many branches at given parameter values
# ----------------------------------------------------------------------------------------------------------------
class _Family:
    """The harmonic-balance residual of a batch of branches as a function of ``(x, λ)``."""

    def __init__(self, system: PolynomialSystem, excitation: Excitation, parameter: str,
                 base: dict[str, np.ndarray], size: int, H: int) -> None:
        self.system = system
        self.excitation = excitation
        self.parameter = parameter
        self.base = base  # parameter name → (size,) values of every branch
        self.size = size
        self.H = H
        self.on_excitation = parameter in _EXCITATION_PARAMETERS
        self.numeric_all = system.numeric(base) if self.on_excitation else None
        if self.numeric_all is not None and self.numeric_all.size != size:
            self.numeric_all = self.numeric_all.take(np.zeros(size, dtype=int))
        self.n = system.n_dofs
        N = aliasing_free_samples(H, max(system.max_degree, 1))
        self.cosT, self.sinT = fourier_tables(2 * H, N)
        self.poly: Any = None

    def arrays(self, lam: np.ndarray, rows: np.ndarray) -> tuple[NumericSystem, InputSpectrum]:
        """Model arrays and input spectrum of branches ``rows`` at parameter values ``lam``."""
        lam = np.asarray(lam, dtype=float)
        if self.on_excitation:
            numeric = self.numeric_all.take(rows)
            field_value = np.abs(lam) if self.parameter == "amplitude" else lam
            exc = self.excitation.with_fields(**{self.parameter: field_value})
            spectrum = exc.spectrum(numeric)
            if self.parameter == "amplitude":  # (the amplitude's sign is a phase: keep λ < 0 continuous)
                spectrum = spectrum.scaled(np.where(lam < 0, -1.0, 1.0))
        else:
            vals = {k: v[rows] for k, v in self.base.items()}
            vals[self.parameter] = lam
            numeric = self.system.numeric(vals)
            spectrum = self.excitation.spectrum(numeric)
        return numeric, spectrum

    def fit(self, lo: float, hi: float) -> None:
        """Represent the kernel's arrays as exact polynomials in ``λ`` over ``[lo, hi]`` where they are.

        The arrays are evaluated at five Chebyshev nodes, fitted (powers
        ``λ^-2 … λ^2`` for the frequency, ``λ^0 … λ^4`` otherwise) and checked at
        two further points to 1e-11 of their size; a model whose arrays are
        not such polynomials (a parameter under a division, say) keeps the
        slower path that rebuilds them at every iterate.
        """
        self.poly = None
        e0 = _FIT_FREQUENCY_POWER if self.parameter == "frequency" else 0
        zref = max(abs(lo), abs(hi))
        k = np.arange(_FIT_NODES)
        nodes = 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.cos(np.pi * (k + 0.5) / _FIT_NODES)
        order = list(_FIT_ORDER)  # five fitted (spread over the span), two checked
        B, rows = self.size, np.arange(self.size)
        samples = []
        omega0 = None
        for lam in nodes[order]:
            numeric, spectrum = self.arrays(np.full(B, lam), rows)
            Fext = complex_to_real(forcing_coefficients(spectrum, numeric, self.H))
            samples.append([a.reshape(B, -1) for a in (numeric.M, numeric.C, numeric.K, numeric.W, numeric.coef,
                                                        numeric.acts, Fext)])
            omega0 = spectrum.omega
            self.pd, self.pv, self.win = numeric.pd, numeric.pv, numeric.win
        z = nodes[order] / zref
        nf = _FIT_TERMS
        V = z[:, None] ** (np.arange(nf)[None, :] + e0)
        fitted = []
        for a in range(len(samples[0])):  # (M, C, K, W, coef, acts, Fext)
            vals = np.stack([smp[a] for smp in samples])  # (7, B, m)
            P = np.linalg.solve(V[:nf], vals[:nf].reshape(nf, -1)).reshape((nf,) + vals.shape[1:])
            size = np.abs(vals).max(initial=0.0)  # (a linear model has no terms: empty arrays)
            for j in range(nf, _FIT_NODES):
                pred = np.tensordot(z[j] ** (np.arange(nf) + e0), P, axes=(0, 0))
                if np.abs(pred - vals[j]).max(initial=0.0) > _FIT_TOL * max(size, _TINY):
                    return
            fitted.append(np.ascontiguousarray(np.moveaxis(P, 0, 1)))  # (B, 5, m)
        self.poly = (zref, e0, np.ascontiguousarray(omega0, dtype=float), tuple(fitted))

    def residual(self, x: np.ndarray, lam: np.ndarray, rows: np.ndarray,
                 jac: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``R (B, nu)``, ``J (B, nu, nu)`` (or empty) and the forcing scale ``(B,)``."""
        numeric, spectrum = self.arrays(lam, rows)
        Fext = complex_to_real(forcing_coefficients(spectrum, numeric, self.H))
        R, J = compiled().hb_residual_batch(np.ascontiguousarray(x), spectrum.omega, numeric.M, numeric.C, numeric.K,
                                      numeric.W, numeric.coef, numeric.acts, numeric.pd, numeric.pv, numeric.win,
                                      np.ascontiguousarray(Fext), self.cosT, self.sinT, self.H, jac,
                                      x.shape[0] * x.size >= _THREADED_WORK)
        scale = np.abs(Fext).reshape(Fext.shape[0], -1).max(axis=1)
        return R, J, np.where(scale > 0, scale, 1.0)


class _Scaled:
    """Scaled unknowns ``y = (x / x_s, λ / λ_s)`` of a batch of lanes (branch directions)."""

    def __init__(self, family: _Family, rows: np.ndarray, xs: np.ndarray, ls: float, fs: np.ndarray) -> None:
        self.family = family
        self.rows = np.asarray(rows, dtype=np.int64)  # lane → branch
        self.xs = xs  # (lanes,)
        self.ls = ls
        self.fs = fs  # (lanes,) forcing scale at the start
        self.nu = family.n * (2 * family.H + 1)

    def split(self, y: np.ndarray, lanes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = (y[:, :-1] * self.xs[lanes, None]).reshape(len(lanes), self.family.n, -1)
        return x, y[:, -1] * self.ls

    def bordered(self, y: np.ndarray, lanes: np.ndarray,
                 column: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Scaled residual ``(B, nu)`` and Jacobian ``[∂R/∂y_x, ∂R/∂y_λ]`` of shape ``(B, nu, nu+1)``.

        ``∂R/∂y_λ`` is a central difference (two residual evaluations) unless ``column`` gives it.
        """
        x, lam = self.split(y, lanes)
        rows = self.rows[lanes]
        R, J, _ = self.family.residual(x, lam, rows, True)
        fs = self.fs[lanes, None]
        A = np.empty((len(lanes), self.nu, self.nu + 1))
        A[:, :, :-1] = J * (self.xs[lanes, None, None] / fs[:, :, None])
        if column is None:
            d = _DIFF_STEP * self.ls
            Rp, _, _ = self.family.residual(x, lam + d, rows, False)
            Rm, _, _ = self.family.residual(x, lam - d, rows, False)
            A[:, :, -1] = (Rp - Rm) * (self.ls / (2.0 * d)) / fs
        else:
            A[:, :, -1] = column
        return R / fs, A

    def correct(self, y0: np.ndarray, c: np.ndarray, g: np.ndarray, t_prev: np.ndarray, lanes: np.ndarray,
                tol: float, max_iter: int) -> tuple[np.ndarray, ...]:
        """Newton on ``R(y) = 0, c·y = g`` from ``y0``, then the tangent oriented along ``t_prev``.

        Returns ``y``, ``ok``, iterations, the unit tangent and the sign of
        ``det [A; t]`` (the bordered Jacobian with the tangent as last row).
        The parameter column ``∂R/∂λ`` is differenced once, at ``y0``, and kept
        (a chord in that column: the converged point does not depend on it, and
        a fold still lies where ``∂R/∂x`` is singular).
        """
        fam = self.family
        if fam.poly is not None:
            zref, e0, omega0, P = fam.poly
            y = np.array(y0, dtype=float, order="C")  # (a copy: the kernel overwrites it)
            work = y.shape[0] * y.shape[1] ** 2
            ok, iters, t, det = compiled().hb_correct(
                y, np.ascontiguousarray(c), np.ascontiguousarray(g, dtype=float), np.ascontiguousarray(t_prev),
                self.rows[lanes], self.xs[lanes], float(self.ls), self.fs[lanes], float(zref),
                int(e0), omega0, fam.parameter == "frequency", P, fam.pd, fam.pv, fam.win, fam.cosT, fam.sinT,
                fam.H, float(tol), int(max_iter), work >= _THREADED_WORK)
            ok &= np.isfinite(y.sum(axis=1) + t.sum(axis=1))
            return y, ok, iters, t, det
        y, ok, iters, A = self._correct_python(y0, c, g, lanes, tol, max_iter)
        t, det = _tangent(A, t_prev)
        return y, ok, iters, t, det

    def _correct_python(self, y0: np.ndarray, c: np.ndarray, g: np.ndarray, lanes: np.ndarray, tol: float,
                        max_iter: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        y = y0.copy()
        B = len(lanes)
        ok = np.zeros(B, dtype=bool)
        iters = np.zeros(B, dtype=int)
        A_last = np.zeros((B, self.nu, self.nu + 1))
        act = np.arange(B)
        prev = np.full(B, np.inf)
        column = np.zeros((B, self.nu))
        for it in range(max_iter + 1):
            if act.size == 0:
                break
            with np.errstate(all="ignore"):
                R, A = self.bordered(y[act], lanes[act], None if it == 0 else column[act])
            if it == 0:
                column = A[:, :, -1].copy()
            rn = np.abs(R).max(axis=1)
            gap = np.abs(np.einsum("bi,bi->b", c[act], y[act]) - g[act])
            A_last[act] = A
            done = (rn <= tol) & (gap <= _GAP_TOL)
            ok[act[done]] = True
            bad = ~np.isfinite(rn) | (rn > _DIVERGED_GROWTH * prev[act]) | (it == max_iter)
            prev[act] = rn
            keep = ~done & ~bad
            act = act[keep]
            if act.size == 0:
                break
            M = np.concatenate([A[keep], c[act][:, None, :]], axis=1)
            rhs = np.concatenate([-R[keep], (g[act] - np.einsum("bi,bi->b", c[act], y[act]))[:, None]], axis=1)
            try:
                dy = np.linalg.solve(M, rhs[..., None])[..., 0]
            except np.linalg.LinAlgError:
                dy = np.stack([_safe_solve(m, r) for m, r in zip(M, rhs)])
            y[act] += dy
            iters[act] += 1
            finite = np.isfinite(dy).all(axis=1)
            act = act[finite]
        return y, ok, iters, A_last


def _safe_solve(M: np.ndarray, r: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(M, r)
    except np.linalg.LinAlgError:
        return np.full_like(r, np.nan)


def _tangent(A: np.ndarray, t_prev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangents from ``[A; t_prev] t = e_last`` (oriented along ``t_prev``) and sign of ``det [A; t]``."""
    B, _, m = A.shape
    M = np.concatenate([A, t_prev[:, None, :]], axis=1)
    e = np.zeros((B, m))
    e[:, -1] = 1.0
    with np.errstate(all="ignore"):
        try:
            t = np.linalg.solve(M, e[..., None])[..., 0]
        except np.linalg.LinAlgError:
            t = np.stack([_safe_solve(mm, ee) for mm, ee in zip(M, e)])
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        # det [A; t] has the sign of det [A; t_prev] (the last row's cofactors are det [A; t_prev] times t)
        sign, _ = np.linalg.slogdet(M)
    return t, sign


# ----------------------------------------------------------------------------------------------------------------
# the stepping loop
# ----------------------------------------------------------------------------------------------------------------
@dataclass
class _Lane:
    """Accepted points of one direction of one branch."""

    y: list = field(default_factory=list)
    t: list = field(default_factory=list)
    det: list = field(default_factory=list)
    status: Status = Status.CONVERGED
    message: str = ""


def _march(scaled: _Scaled, y0: np.ndarray, t0: np.ndarray, bounds: tuple[float, float],
           opts: Continuation) -> list[_Lane]:
    """Continue every lane from ``(y0, t0)`` (scaled) until it leaves ``bounds`` (scaled λ) or stops.

    Compiled (:func:`_kernels.hb_march`, no Python per step) where the model's
    arrays are polynomials in the parameter; otherwise a Python loop over
    batched corrector calls with the same step control.
    """
    if scaled.family.poly is not None:
        return _march_compiled(scaled, y0, t0, bounds, opts)
    return _march_python(scaled, y0, t0, bounds, opts)


#: output rows per lane and call of the compiled march (a lane still going when they are full is resumed)
_MARCH_CAPACITY = 512


def _march_compiled(scaled: _Scaled, y0: np.ndarray, t0: np.ndarray, bounds: tuple[float, float],
                    opts: Continuation) -> list[_Lane]:
    fam = scaled.family
    zref, e0, omega0, P = fam.poly
    B, m = y0.shape
    y = np.array(y0, dtype=float, order="C")
    t = np.array(t0, dtype=float, order="C")
    h = np.full(B, float(opts.step))
    count = np.ones(B, dtype=np.int64)
    state = np.zeros(B, dtype=np.int64)
    fopts = np.array([opts.tol, opts.min_step, opts.max_step, math.cos(opts.max_turn), bounds[0], bounds[1]])
    iopts = np.array([opts.max_iter, opts.max_points], dtype=np.int64)
    lanes = [_Lane(y=[y[b].copy()], t=[t[b].copy()], det=[np.nan]) for b in range(B)]
    threads = B * m * m >= _THREADED_WORK
    rows = scaled.rows
    while (state == codes.MARCH_ACTIVE).any():
        cap = int(min(_MARCH_CAPACITY, opts.max_points))
        Y, T, D, used = compiled().hb_march(y, t, h, count, state, cap, rows, scaled.xs, float(scaled.ls), scaled.fs,
                                      float(zref), int(e0), omega0, fam.parameter == "frequency", P, fam.pd, fam.pv,
                                      fam.win, fam.cosT, fam.sinT, fam.H, fopts, iopts, threads)
        for b in range(B):
            k = int(used[b])
            lanes[b].y.extend(Y[b, :k])
            lanes[b].t.extend(T[b, :k])
            lanes[b].det.extend(D[b, :k])
    for b, lane in enumerate(lanes):
        lam = scaled.ls * y[b, -1]
        if state[b] == codes.MARCH_END:
            lane.message = f"reached the end of the span at {lam:.10g}"
        elif state[b] == codes.MARCH_MAX_POINTS:
            lane.message = f"stopped after max_points={opts.max_points} points"
        else:
            lane.status = Status.FAILED
            lane.message = (f"step fell below min_step={opts.min_step:g} at {lam:.10g} "
                            "(corrector failed; a singular point or a very sharp turn)")
    return lanes


def _march_python(scaled: _Scaled, y0: np.ndarray, t0: np.ndarray, bounds: tuple[float, float],
                  opts: Continuation) -> list[_Lane]:
    B = y0.shape[0]
    lanes = [_Lane() for _ in range(B)]
    y = y0.copy()
    t = t0.copy()
    h = np.full(B, float(opts.step))
    active = np.ones(B, dtype=bool)
    lo, hi = bounds
    cos_turn = math.cos(opts.max_turn)
    for b in range(B):
        lanes[b].y.append(y[b].copy())
        lanes[b].t.append(t[b].copy())
        lanes[b].det.append(np.nan)
    count = np.ones(B, dtype=int)
    while active.any():
        idx = np.flatnonzero(active)
        yp = y[idx] + h[idx, None] * t[idx]
        c = t[idx]
        g = (c * yp).sum(axis=1)
        yn, ok, iters, tn, det = scaled.correct(yp, c, g, c, idx, opts.tol, opts.max_iter)
        ok &= (tn * c).sum(axis=1) >= cos_turn  # (NaN compares False)
        # a step that leaves the span: the last point is put on the bound itself
        lam_n = yn[:, -1]
        out = ok & ((lam_n > hi) | (lam_n < lo))
        if out.any():
            oi = np.flatnonzero(out)
            bound = np.where(yn[oi, -1] > hi, hi, lo)
            frac = (bound - y[idx[oi], -1]) / (yn[oi, -1] - y[idx[oi], -1])
            yb0 = y[idx[oi]] + frac[:, None] * (yn[oi] - y[idx[oi]])
            e = np.zeros_like(yb0)
            e[:, -1] = 1.0
            yb, okb, _, tb, detb = scaled.correct(yb0, e, bound, t[idx[oi]], idx[oi], opts.tol, opts.max_iter)
            yn[oi], tn[oi], det[oi] = yb, tb, detb
            ok[oi] = okb
        for k, b in enumerate(idx.tolist()):
            lane = lanes[b]
            if ok[k]:
                lane.y.append(yn[k])
                lane.t.append(tn[k])
                lane.det.append(det[k])
                y[b], t[b] = yn[k], tn[k]
                count[b] += 1
                if out[k]:
                    active[b] = False
                    lane.message = f"reached the end of the span at {scaled.ls * yn[k, -1]:.10g}"
                elif count[b] >= opts.max_points:
                    active[b] = False
                    lane.message = f"stopped after max_points={opts.max_points} points"
                else:
                    it = iters[k]
                    grow = (_GROW_FAST if it <= _FAST_ITER else _GROW_MEDIUM if it <= _MEDIUM_ITER
                            else _SHRINK_SLOW if it >= _SLOW_ITER else 1.0)
                    h[b] = min(h[b] * grow, opts.max_step)
            else:
                h[b] *= _SHRINK_REJECTED
                if h[b] < opts.min_step:
                    active[b] = False
                    lane.status = Status.FAILED
                    lane.message = (f"step fell below min_step={opts.min_step:g} at {scaled.ls * y[b, -1]:.10g} "
                                    "(corrector failed; a singular point or a very sharp turn)")
    return lanes


# ----------------------------------------------------------------------------------------------------------------
# special points
# ----------------------------------------------------------------------------------------------------------------
def _floquet(family: _Family, opts: Continuation, x: np.ndarray, lam: np.ndarray, rows: np.ndarray) -> np.ndarray:
    numeric, spectrum = family.arrays(lam, rows)
    hb = HarmonicBalance(harmonics=family.H, floquet_steps=opts.floquet_steps)
    return hb._floquet(numeric, spectrum, x, family.H)


def _tests(mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Period-doubling ``Π Re(1+μ)`` sign test and the Neimark–Sacker test ``max|μ_complex| − 1``."""
    pd = np.prod(1.0 + mu, axis=1).real
    cplx = np.abs(mu.imag) > _COMPLEX_TOL * np.maximum(np.abs(mu), _TINY)
    ns = np.where(cplx, np.abs(mu), -np.inf).max(axis=1) - 1.0
    return pd, ns


def _locate(scaled: _Scaled, family: _Family, opts: Continuation, cases: list[tuple[int, int, str, np.ndarray,
            np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """Bisect each case ``(lane, index, kind, y_i, t_i, y_j)`` along ``t_i`` for the sign change of its test.

    Returns per case the located ``y``, its tangent, its multipliers and the final bracket width.
    """
    C = len(cases)
    lanes = np.array([c[0] for c in cases])
    kinds = [c[2] for c in cases]
    yi = np.stack([c[3] for c in cases])
    ti = np.stack([c[4] for c in cases])
    yj = np.stack([c[5] for c in cases])
    s_lo = np.zeros(C)
    s_hi = np.einsum("bi,bi->b", ti, yj - yi)
    base = np.einsum("bi,bi->b", ti, yi)

    def test(y: np.ndarray, t_new: np.ndarray, det: np.ndarray, mu: np.ndarray) -> np.ndarray:
        pd, ns = _tests(mu)
        out = np.empty(C)
        for k, kind in enumerate(kinds):
            out[k] = {"fold": t_new[k, -1], "branch-point": det[k], "period-doubling": pd[k],
                      "neimark-sacker": ns[k]}[kind]
        return out

    need_mu = any(k in ("period-doubling", "neimark-sacker") for k in kinds)

    def evaluate(s: np.ndarray, y_start: np.ndarray) -> tuple[np.ndarray, ...]:
        y, ok, _, t_new, det = scaled.correct(y_start, ti, base + s, ti, lanes, opts.tol, opts.max_iter)
        if need_mu:
            x, lam = scaled.split(y, lanes)
            mu = _floquet(family, opts, x, lam, scaled.rows[lanes])
        else:
            mu = np.zeros((C, 2 * family.n), dtype=complex)
        return y, t_new, det, mu, ok

    y_lo = yi.copy()
    # the sign at the bracket's lower end, from the accepted point itself
    y0, t0, d0, mu0, _ = evaluate(s_lo, yi)
    f_lo = np.sign(test(y0, t0, d0, mu0))
    y_best, t_best, mu_best = y0, t0, mu0
    # a branch point is bracketed less tightly: next to it the corrector is singular in the direction of the
    # other branch, and rounding there would be amplified onto it
    goal = np.array([max(opts.locate_tol, _BRANCH_POINT_BRACKET) if k == "branch-point" else opts.locate_tol
                     for k in kinds])
    for _ in range(_LOCATE_MAX_BISECTIONS):
        width = s_hi - s_lo
        if np.all(width <= goal):
            break
        s_mid = 0.5 * (s_lo + s_hi)
        y_start = y_lo + (s_mid - s_lo)[:, None] * ti
        y, t_new, det, mu, ok = evaluate(s_mid, y_start)
        f = np.sign(test(y, t_new, det, mu))
        same = (f == f_lo) & ok
        s_lo = np.where(same, s_mid, s_lo)
        y_lo = np.where(same[:, None], y, y_lo)
        s_hi = np.where(~same, s_mid, s_hi)
        y_best = np.where(ok[:, None], y, y_best)
        t_best = np.where(ok[:, None], t_new, t_best)
        mu_best = np.where(ok[:, None], mu, mu_best)
    if opts.stability and not need_mu:
        x, lam = scaled.split(y_best, lanes)
        mu_best = _floquet(family, opts, x, lam, scaled.rows[lanes])
    # next to a branch point the tangent of the bordered system turns towards the other branch: keep the
    # branch's own direction there
    t_best = np.where(np.array([k == "branch-point" for k in kinds])[:, None], ti, t_best)
    return [(y_best[k], t_best[k], mu_best[k], float(s_hi[k] - s_lo[k])) for k in range(C)]


# ----------------------------------------------------------------------------------------------------------------
# public entry points
# ----------------------------------------------------------------------------------------------------------------
def _check_parameter(system: PolynomialSystem, excitation: Excitation, parameter: Any) -> str:
    if not isinstance(parameter, str):
        raise SolverOptionError(f"continuation parameter must be a name, got {parameter!r}")
    if parameter in _EXCITATION_PARAMETERS:
        if parameter not in excitation.sweepable:
            raise ExcitationError(f"{type(excitation).__name__} has no field '{parameter}' to continue in")
        value = getattr(excitation, parameter)
        if np.size(value) != 1:
            raise ExcitationError(f"excitation {parameter} must be a scalar for a continuation in it")
        return parameter
    if parameter not in system.parameter_names:
        names = ", ".join((*_EXCITATION_PARAMETERS, *system.parameter_names))
        raise ModelError(f"unknown continuation parameter '{parameter}' (parameters: {names})")
    return parameter


def _check_span(span: Any, parameter: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in span)
    except (TypeError, ValueError):
        raise SolverOptionError(f"span of {parameter} must be (lo, hi), got {span!r}") from None
    if isinstance(span, str) or not (math.isfinite(lo) and math.isfinite(hi)):
        raise SolverOptionError(f"span of {parameter} must be two finite numbers, got {span!r}")
    if not lo < hi:
        raise SolverOptionError(f"span of {parameter} must have lo < hi, got [{lo:g}, {hi:g}]")
    if parameter == "frequency" and lo <= 0:
        raise SolverOptionError(f"span of frequency must be positive, got [{lo:g}, {hi:g}]")
    return lo, hi


def continue_branches(
    system: PolynomialSystem,
    excitation: Excitation,
    parameter: str,
    span: Sequence[float],
    *,
    start: float | None = None,
    values: Mapping[str, Any] | None = None,
    initial: Any = None,
    outputs: Sequence[str] | None = None,
    threads: int | None = None,
    compute: Compute | None = None,
    chunk_size: int | None = None,
    **options: Any,
) -> tuple[Branch, ...]:
    """Continue one branch per parameter point of a batch, all together.

    Parameters
    ----------
    system
        The model.
    excitation
        A periodic excitation; for ``parameter = "frequency"`` or ``"amplitude"``
        its field of that name is replaced along the branch.
    parameter
        ``"frequency"`` (rad/s), ``"amplitude"`` or the name of a model parameter.
    span
        ``(lo, hi)``: the branch is followed while the parameter stays inside.
    start
        Parameter value of the start point (default ``lo``; continued forward).
        Inside the span, the branch is continued in both directions.
    values
        Other parameters' values, scalars or 1-D arrays of one length ``B``:
        one branch per point.
    initial
        Starting guess for the start point: a :class:`~ofrf.solve.SteadyState`
        or complex dof harmonics ``(B, n, H'+1)`` (e.g. an orbit reached from
        rest by the time domain, to start on a branch HB's default start misses).
    outputs
        Outputs computed along the branch (default: all).
    threads
        threads of the compiled march (default: chosen by the number of branches and the cores free
        right now; see :func:`ofrf._threads.choose_threads`).
    compute
        Where the branches run (:class:`ofrf.compute.Compute`; default this process). On a cluster the
        batch is split into tasks of ``chunk_size`` branches.
    chunk_size
        Branches per batch call (default: all in one here, :data:`BRANCH_CHUNK` on a cluster). The branches
        equal those of a local run with the same ``chunk_size`` bit for bit, and those of one batch to
        round-off (the lanes are independent; the batched linear algebra sums in another order).
    **options
        Fields of :class:`Continuation` (``harmonics``, ``step``, ``max_step``, …).

    Returns
    -------
    tuple of Branch
        One per parameter point, in order.

    Raises
    ------
    OfrfError
        Unknown parameter or option, a span of zero length, a start outside
        the span, or a start point where harmonic balance finds no orbit.
    """
    lanes = max((int(np.size(v)) for v in (values or {}).values()), default=1)
    distributed = compute is not None and compute.distributed
    if chunk_size is None and not distributed:
        with kernel_threads(lanes, threads=threads):
            return _continue_branches(system, excitation, parameter, span, start=start, values=values,
                                      initial=initial, outputs=outputs, **options)
    size = BRANCH_CHUNK if chunk_size is None else int(chunk_size)
    if size < 1:
        raise SolverOptionError(f"chunk_size must be ≥ 1, got {chunk_size}")
    Continuation(**options)  # (bad options: one error here, before any task starts)
    init = initial.dof_harmonics if hasattr(initial, "dof_harmonics") else initial
    tasks = []
    for lo in range(0, lanes, size):
        hi = min(lanes, lo + size)
        part = {k: (np.asarray(v)[lo:hi] if np.size(v) == lanes and lanes > 1 else v) for k, v in (values or {}).items()}
        part_init = None if init is None else np.asarray(init)[lo:hi]
        tasks.append((_BranchChunk(system=system, excitation=excitation, parameter=parameter, span=tuple(span),
                                   start=start, values=part or None, initial=part_init, outputs=outputs,
                                   threads=threads, options=dict(options), first_lane=lo),))
    done: list[Any] = [None] * len(tasks)
    with cluster(compute) as client:
        run_tasks(_branch_chunk, tasks, client=client, on_result=done.__setitem__)
    return tuple(b for chunk in done for b in chunk)


#: branches per task of a continuation batch on a cluster (enough lanes for a worker's threads, and tasks
#: small enough to spread a batch of hundreds over the workers)
BRANCH_CHUNK = 16


@dataclass(frozen=True, kw_only=True)
class _BranchChunk:
    """The arguments of one task of a chunked :func:`continue_branches` (branches ``first_lane…``)."""

    system: PolynomialSystem
    excitation: Excitation
    parameter: str
    span: tuple[float, ...]
    start: float | None
    values: Mapping[str, Any] | None
    initial: Any
    outputs: Sequence[str] | None
    threads: int | None
    options: dict[str, Any]
    first_lane: int


def _branch_chunk(job: _BranchChunk) -> tuple[Branch, ...]:
    """The branches of one chunk of a batch (runs here or on a worker)."""
    lanes = max((int(np.size(v)) for v in (job.values or {}).values()), default=1)
    with kernel_threads(lanes, threads=job.threads):
        return _continue_branches(job.system, job.excitation, job.parameter, job.span, start=job.start,
                                  values=job.values, initial=job.initial, outputs=job.outputs,
                                  first_lane=job.first_lane, **job.options)


def _continue_branches(system: PolynomialSystem, excitation: Excitation, parameter: str, span: Sequence[float], *,
                       start: float | None, values: Mapping[str, Any] | None, initial: Any,
                       outputs: Sequence[str] | None, first_lane: int | None = None,
                       **options: Any) -> tuple[Branch, ...]:
    """:func:`continue_branches` once its thread count is set (``first_lane``: the index of the first branch
    of a chunk in the whole batch, for messages)."""
    from .api import _selected_outputs

    opts = Continuation(**options)
    if not isinstance(excitation, Excitation):
        raise ExcitationError(f"excitation must be a Sine, BaseSine or Multitone, got {type(excitation).__name__}")
    parameter = _check_parameter(system, excitation, parameter)
    lo, hi = _check_span(span, parameter)
    if values is not None and parameter in values:
        raise SolverOptionError(f"{parameter} is the continuation parameter; give it as start/span, not in values")
    lam0 = _check_start(start, lo, hi)
    direction = opts.direction or ("forward" if lam0 == lo else "backward" if lam0 == hi else "both")
    names, index = _selected_outputs(system, outputs)
    first = _start_solution(system, excitation, parameter, lam0, values, initial, opts, names[:1], first_lane)
    B = first.size
    base = {k: np.asarray(v, dtype=float) for k, v in first.values.items() if k != parameter}
    family = _Family(system, excitation, parameter, base, B, opts.harmonics)
    family.fit(lo, hi)
    scaled, y0, t0 = _start_lanes(family, first, lam0, (lo, hi), direction, opts)
    lane_pts = _march(scaled, y0, t0, (lo / scaled.ls, hi / scaled.ls), opts)
    rows = scaled.rows
    branches = []
    for b in range(B):
        ids = [k for k in range(len(rows)) if rows[k] == b]
        branches.append(_assemble(scaled, family, opts, [lane_pts[k] for k in ids], ids, names, index, b))
    return tuple(branches)


def _check_start(start: Any, lo: float, hi: float) -> float:
    if start is None:
        return lo
    if isinstance(start, bool) or not isinstance(start, (int, float, np.floating, np.integer)):
        raise SolverOptionError(f"start must be a number, got {start!r}")
    lam0 = float(start)
    if not lo <= lam0 <= hi:
        raise SolverOptionError(f"start {lam0:g} lies outside the span [{lo:g}, {hi:g}]")
    return lam0


def _start_solution(system: PolynomialSystem, excitation: Excitation, parameter: str, lam0: float,
                    values: Mapping[str, Any] | None, initial: Any, opts: Continuation,
                    names: tuple[str, ...], first_lane: int | None = None) -> Any:
    """Harmonic balance at the start point, at the branch's fixed ``H``; an error where it finds no orbit."""
    from .api import steady_state
    from .result import SteadyState

    if parameter in _EXCITATION_PARAMETERS:
        exc0 = excitation.with_fields(**{parameter: lam0})
        vals0 = dict(values or {})
    else:
        exc0 = excitation
        vals0 = {**(values or {}), parameter: lam0}
    init = initial.dof_harmonics if isinstance(initial, SteadyState) else initial
    # (the branch is followed at the H the caller fixed: no truncation check here)
    first = steady_state(system, exc0, values=vals0, initial=init, harmonics=opts.harmonics, stability=False,
                         truncation_tol=math.inf, continuation="amplitude", outputs=names)
    bad = [i for i, s in enumerate(first.status) if not s.valid]
    if bad:
        i = bad[0]
        raise SolverOptionError(
            f"start point {parameter}={lam0:g}"
            + (f" (branch {i + (first_lane or 0)})" if first.size > 1 or first_lane is not None else "")
            + f": harmonic balance found no orbit to continue from ({first.message[i]}); give initial= or "
            "another start"
        )
    return first


def _start_lanes(family: _Family, first: Any, lam0: float, span: tuple[float, float], direction: str,
                 opts: Continuation) -> tuple[_Scaled, np.ndarray, np.ndarray]:
    """The scaled lanes (one per branch and direction), their start polished on the bordered system, and
    their first tangents along ±λ."""
    B = first.size
    x0 = complex_to_real(first.dof_harmonics)  # (B, n, L)
    xs = np.maximum(np.abs(x0).reshape(B, -1).max(axis=1), _TINY)
    ls = span[1] - span[0]
    _, _, fs = family.residual(x0, np.full(B, lam0), np.arange(B), False)
    dirs = {"forward": (1.0,), "backward": (-1.0,), "both": (1.0, -1.0)}[direction]
    rows = np.concatenate([np.arange(B) for _ in dirs])
    signs = np.concatenate([np.full(B, s) for s in dirs])
    scaled = _Scaled(family, rows, np.tile(xs, len(dirs)), ls, np.tile(fs, len(dirs)))
    y0 = np.concatenate([(x0.reshape(B, -1) / xs[:, None]), np.full((B, 1), lam0 / ls)], axis=1)
    y0 = np.tile(y0, (len(dirs), 1))
    e = np.zeros_like(y0)
    e[:, -1] = 1.0
    y0, ok0, _, t0, _ = scaled.correct(y0, e, y0[:, -1].copy(), e * signs[:, None], np.arange(len(rows)),
                                       opts.tol, opts.max_iter)
    if not ok0.all():
        raise SolverOptionError(f"start point {family.parameter}={lam0:g}: the corrector did not converge there")
    return scaled, y0, t0


def _assemble(scaled: _Scaled, family: _Family, opts: Continuation, parts: list[_Lane], lane_ids: list[int],
              names: tuple[str, ...], index: Any, b: int) -> Branch:
    """One branch from its lanes: backward lane reversed, then the forward lane; outputs, stability, specials."""
    if len(parts) == 2:  # (forward, backward): the backward lane runs first, reversed; the start point once
        fwd, bwd = parts
        ys = bwd.y[::-1] + fwd.y[1:]
        ts = [-t for t in bwd.t[::-1]] + fwd.t[1:]
        dets = [-d for d in bwd.det[::-1]][:-1] + [np.nan] + fwd.det[1:]
        ends = ((bwd.status, bwd.message), (fwd.status, fwd.message))
        lane = lane_ids[0]
    else:
        only = parts[0]
        ys, ts, dets = only.y, only.t, only.det
        ends = ((Status.CONVERGED, "start of the branch"), (only.status, only.message))
        lane = lane_ids[0]
    Y = np.stack(ys)
    T = np.stack(ts)
    P = Y.shape[0]
    lanes = np.full(P, lane)
    x, lam = scaled.split(Y, lanes)
    Q = real_to_complex(x)
    rows = np.full(P, b)
    numeric, spectrum = family.arrays(lam, rows)
    _, Yout = output_harmonics(numeric, spectrum, family.H, Q=Q, outputs=index)
    harmonics = {name: Yout[:, i] for i, name in enumerate(names)}
    n = family.n
    if opts.stability:
        mu = _floquet(family, opts, x, lam, rows)
        stable = np.abs(mu).max(axis=1) <= 1.0 + opts.stability_tol
    else:
        mu = np.full((P, 2 * n), np.nan + 0j)
        stable = np.ones(P, dtype=bool)
    arclength = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Y, axis=0), axis=1))])
    status = tuple(Status.CONVERGED if s else Status.UNSTABLE for s in stable)
    if opts.stability:
        message = tuple(
            "harmonic balance on the branch (H={}); {}".format(
                family.H, "stable" if s else f"unstable: largest Floquet multiplier |μ| = {m:.6g} > 1")
            for s, m in zip(stable, np.abs(mu).max(axis=1)))
    else:
        message = tuple(f"harmonic balance on the branch (H={family.H}); stability not checked" for _ in range(P))

    specials: list[SpecialPoint] = []
    if opts.special_points and P > 1:
        specials = _special_points(scaled, family, opts, Y, T, np.array(dets, dtype=float), mu, lanes)
    fixed = {k: float(v[b]) for k, v in family.base.items()}
    return Branch(
        system=family.system, excitation=family.excitation, parameter=family.parameter, values=lam,
        dof_harmonics=Q, output_harmonics=harmonics, status=status, message=message, stable=stable,
        floquet_multipliers=mu, arclength=arclength, special_points=tuple(specials),
        end_status=(ends[0][0], ends[1][0]), end_message=(ends[0][1], ends[1][1]), fixed=fixed, options=opts,
        _y=Y, _tangent=T, _scales=(scaled.xs[lane], scaled.ls, scaled.fs[lane]),
    )


def _special_points(scaled: _Scaled, family: _Family, opts: Continuation, Y: np.ndarray, T: np.ndarray,
                    det: np.ndarray, mu: np.ndarray, lanes: np.ndarray) -> list[SpecialPoint]:
    """Detect sign changes of the test functions between consecutive points and locate them."""
    P = Y.shape[0]
    cases = []
    fold = np.sign(T[:, -1])
    for i in range(P - 1):
        if fold[i] * fold[i + 1] < 0:
            cases.append((i, "fold"))
    # the determinant's sign at the start point of a two-sided branch is not computed: compare across it
    d = det.copy()
    last = np.nan
    for i in range(P):
        if np.isnan(d[i]):
            continue
        if not np.isnan(last) and d[i] * last < 0:
            j = i - 1 if not np.isnan(det[i - 1]) else i - 2
            cases.append((max(j, 0), "branch-point"))
        last = d[i]
    if opts.stability:
        pd, ns = _tests(mu)
        for i in range(P - 1):
            if np.sign(pd[i]) * np.sign(pd[i + 1]) < 0:
                cases.append((i, "period-doubling"))
            if np.sign(ns[i]) * np.sign(ns[i + 1]) < 0 and np.isfinite(ns[i]) and np.isfinite(ns[i + 1]):
                cases.append((i, "neimark-sacker"))
    if not cases:
        return []
    cases.sort()
    raw = [(int(lanes[i]), i, kind, Y[i], T[i], Y[i + 1]) for i, kind in cases]
    located = _locate(scaled, family, opts, raw)
    out = []
    for (i, kind), (y, t, m, width) in zip(cases, located):
        x, lam = scaled.split(y[None, :], lanes[i:i + 1])
        if kind == "fold":
            msg = f"fold (limit point): the branch turns back in {family.parameter}"
        elif kind == "branch-point":
            msg = "branch point: a real Floquet multiplier passes +1 without a fold (another branch crosses)"
        elif kind == "period-doubling":
            msg = "period doubling: a real Floquet multiplier passes through -1"
        else:
            msg = "Neimark-Sacker: a complex pair of Floquet multipliers crosses the unit circle"
        msg += f"; located to an arclength bracket of {width:.1e} (scaled)"
        out.append(SpecialPoint(kind=kind, index=i, parameter=float(lam[0]),
                                dof_harmonics=real_to_complex(x)[0], multipliers=m if opts.stability else
                                np.full(2 * family.n, np.nan + 0j), message=msg, _y=y, _tangent=t))
    return out


def continue_branch(
    system: PolynomialSystem,
    excitation: Excitation,
    parameter: str,
    span: Sequence[float],
    *,
    start: float | None = None,
    values: Mapping[str, Any] | None = None,
    initial: Any = None,
    outputs: Sequence[str] | None = None,
    **options: Any,
) -> Branch:
    """Continue one branch of periodic orbits in ``parameter`` over ``span``.

    Pseudo-arclength continuation of harmonic-balance solutions (fixed
    ``harmonics``) through folds, with the Floquet stability of every point
    and the special points located (see the module docstring).

    Parameters
    ----------
    system
        The model.
    excitation
        A periodic excitation.
    parameter
        ``"frequency"`` (rad/s), ``"amplitude"`` or a model parameter's name.
    span
        ``(lo, hi)``, the range of the parameter followed.
    start
        Start value (default ``lo``, continued forward; inside the span: both directions).
    values
        Other parameters' values (scalars: one branch; see :func:`continue_branches` for a batch).
    initial
        Starting guess at the start point (:class:`~ofrf.solve.SteadyState` or dof harmonics).
    outputs
        Outputs computed along the branch (default: all).
    **options
        Fields of :class:`Continuation`.

    Returns
    -------
    Branch

    Examples
    --------
    >>> from ofrf.model import PolynomialSystem, Term, Input, Output
    >>> from ofrf.excitation import Sine
    >>> duffing = PolynomialSystem(dofs=("q",), mass=1.0, damping=0.05, stiffness=1.0,
    ...     inputs=(Input("u", kind="force", forcing={"q": 1.0}),),
    ...     terms=(Term(0.1, displacement={"q": 3}),), outputs=(Output("q", displacement={"q": 1}),))
    >>> br = continue_branch(duffing, Sine(0.18, 0.5, phase=np.pi / 2), "frequency", (0.5, 1.6), harmonics=1)
    >>> [p.kind for p in br.special_points]
    ['fold', 'fold']
    """
    out = continue_branches(system, excitation, parameter, span, start=start, values=values, initial=initial,
                            outputs=outputs, **options)
    if len(out) != 1:
        raise SolverOptionError(f"continue_branch follows one branch; values give {len(out)} (use continue_branches)")
    return out[0]


def switch_branch(branch: Branch, point: SpecialPoint, *, step: float | None = None,
                  span: Sequence[float] | None = None, **options: Any) -> tuple[Branch, ...]:
    """Leave a branch point onto the bifurcated branch, in both directions.

    The second direction of the two-dimensional null space of the bordered
    Jacobian at the branch point (orthogonal to the branch's own tangent)
    gives the predictor; each direction is then continued as a branch of its
    own.

    Parameters
    ----------
    branch
        The branch the point lies on.
    point
        One of ``branch.special("branch-point")``.
    step
        First step along the new direction (scaled; default ``branch.options.step``).
    span
        Parameter range for the new branches (default: the parameter range ``branch`` covers).
    **options
        :class:`Continuation` fields to change for the new branches.

    Returns
    -------
    tuple of Branch
        The two halves of the bifurcated branch (one per direction).

    Raises
    ------
    SolverOptionError
        If ``point`` is not a branch point of ``branch`` or no second branch is found there.
    """
    if not isinstance(point, SpecialPoint) or point.kind != "branch-point" or point not in branch.special_points:
        raise SolverOptionError("switch_branch needs one of the branch's own branch points")
    with kernel_threads(1):  # (two lanes: one thread)
        return _switch_branch(branch, point, step=step, span=span, **options)


def _switch_branch(branch: Branch, point: SpecialPoint, *, step: float | None, span: Sequence[float] | None,
                   **options: Any) -> tuple[Branch, ...]:
    """:func:`switch_branch` once its thread count is set."""
    opts = dataclasses.replace(branch.options, **options) if options else branch.options
    xs, ls, fs = branch._scales
    family = _Family(branch.system, branch.excitation, branch.parameter,
                     {k: np.array([v]) for k, v in branch.fixed.items()}, 1, branch.harmonics)
    lo, hi = (float(branch.values.min()), float(branch.values.max())) if span is None else _check_span(
        span, branch.parameter)
    family.fit(lo, hi)
    scaled = _Scaled(family, np.zeros(2, dtype=int), np.full(2, xs), ls, np.full(2, fs))
    y_bp = point._y
    _, A = scaled.bordered(y_bp[None, :], np.zeros(1, dtype=int))
    _, _, Vt = np.linalg.svd(A[0])
    t1 = point._tangent / np.linalg.norm(point._tangent)
    cand = Vt[-2:]  # the two directions of the (near) null space
    proj = cand - np.outer(cand @ t1, t1)
    t2 = proj[np.argmax(np.linalg.norm(proj, axis=1))]
    t2 /= np.linalg.norm(t2)
    # first step: a small fraction of the orbit's own size (the bifurcated branch bends away quadratically)
    h = float(step) if step is not None else min(opts.step,
                                                  _SWITCH_STEP_FRACTION * float(np.linalg.norm(y_bp[:-1])))
    c = np.stack([t2, -t2])
    lanes = np.arange(2)
    for _ in range(_SWITCH_TRIES):
        y0 = np.stack([y_bp + h * t2, y_bp - h * t2])
        g = np.einsum("bi,bi->b", c, y0)
        y1, ok, _, t_new, _ = scaled.correct(y0, c, g, c, lanes, opts.tol, opts.max_iter)
        if ok.all():
            break
        h *= _SWITCH_SHRINK
    else:
        raise SolverOptionError(f"branch point at {point.parameter:.6g}: no bifurcated branch found (corrector failed)")
    lane_pts = _march(scaled, y1, t_new, (min(lo, hi) / ls, max(lo, hi) / ls), opts)
    names = branch.output_names
    index = [branch.system.output_names.index(nm) for nm in names]
    out = []
    for k in range(2):
        start = _Lane(y=[y_bp.copy()] + lane_pts[k].y, t=[t_new[k].copy()] + lane_pts[k].t,
                      det=[np.nan] + lane_pts[k].det, status=lane_pts[k].status, message=lane_pts[k].message)
        out.append(_assemble(scaled, family, opts, [start], [k], names, index, 0))
    return tuple(out)
