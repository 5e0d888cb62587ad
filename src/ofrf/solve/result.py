"""The :class:`SteadyState` result."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..status import Status, valid_mask
from .evaluate import output_samples
from .harmonics import synthesize

if TYPE_CHECKING:  # pragma: no cover
    import xarray

    from ..excitation.signals import Excitation, InputSpectrum
    from ..model.numeric import NumericSystem
    from ..model.system import PolynomialSystem

__all__ = ["SteadyState"]


def _parseval_rms(Y: np.ndarray) -> np.ndarray:
    """RMS over one period from two-sided harmonics ``(..., H+1)``: sqrt(|Y0|² + 2 Σ_k≥1 |Yk|²)."""
    return np.sqrt(np.abs(Y[..., 0]) ** 2 + 2.0 * np.sum(np.abs(Y[..., 1:]) ** 2, axis=-1))


@dataclass(frozen=True, repr=False, kw_only=True)
class SteadyState:
    """Periodic steady states of a batch of ``B`` model points.

    Harmonics use the two-sided complex convention of :mod:`ofrf.solve.harmonics`:
    ``y(t) = Σ_k Y_k e^{jkωt}``; :meth:`amplitude` is ``2|Y_k|`` (the thesis's
    ``2|F(jω)|``) for k ≥ 1.

    Attributes
    ----------
    system, excitation
        What was solved.
    method
        ``"hb"`` or ``"time"`` (with the integrator in :attr:`details`).
    values
        Parameter name → values, shape ``(B,)``.
    frequency
        Fundamental angular frequency, rad/s, shape ``(B,)``.
    dof_harmonics
        Complex harmonics k = 0…H of every dof, shape ``(B, n, H+1)``.
    output_harmonics
        Output name → complex harmonics, shape ``(B, H+1)``: every output of the model, or those asked
        for (``steady_state(..., outputs=...)``).
    status
        :class:`~ofrf.status.Status` per point, object array of shape ``(B,)``.
    message
        One explanatory line per point.
    harmonics_used
        Harmonic count of the solution per point (HB: the truncation order
        reached; time domain: harmonics resolved by the sampling).
    residual
        HB: relative max-norm of the balance residual; time domain: estimated
        relative distance to the periodic orbit. Shape ``(B,)``.
    iterations
        Newton iterations (HB) or integrated periods (time domain), ``(B,)``.
    floquet_multipliers
        Eigenvalues of the monodromy matrix, shape ``(B, 2n)`` (HB with
        stability check), else ``None``.
    details
        Method-specific diagnostics (truncation measures, timings).
    """

    system: PolynomialSystem
    excitation: Excitation
    method: str
    values: dict[str, np.ndarray]
    frequency: np.ndarray
    dof_harmonics: np.ndarray
    output_harmonics: dict[str, np.ndarray]
    status: np.ndarray
    message: tuple[str, ...]
    harmonics_used: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray
    floquet_multipliers: np.ndarray | None
    details: dict[str, Any] = field(default_factory=dict)
    _numeric: NumericSystem | None = None
    _spectrum: InputSpectrum | None = None

    def __post_init__(self) -> None:
        # a point that is not a periodic solution carries no numbers, whatever its solver left there
        bad = ~valid_mask(self.status)
        if bad.any():
            Q = np.array(self.dof_harmonics, dtype=complex)
            Q[bad] = np.nan
            object.__setattr__(self, "dof_harmonics", Q)
            Y = {}
            for name, v in self.output_harmonics.items():
                v = np.array(v, dtype=complex)
                v[bad] = np.nan
                Y[name] = v
            object.__setattr__(self, "output_harmonics", Y)

    # -- sizes -------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.frequency.shape[0])

    @property
    def size(self) -> int:
        """Batch size ``B``."""
        return len(self)

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the outputs whose harmonics were computed."""
        return tuple(self.output_harmonics)

    @property
    def converged(self) -> np.ndarray:
        """``status == converged`` per point, shape ``(B,)``."""
        return np.asarray(self.status, dtype=object) == Status.CONVERGED

    @property
    def valid(self) -> np.ndarray:
        """Which points carry a periodic solution (``converged``, ``unstable`` or ``unchecked``), ``(B,)``;
        the others hold NaN."""
        return valid_mask(self.status)

    @property
    def all_converged(self) -> bool:
        """True when every point converged (and is stable where checked)."""
        return bool(self.converged.all())

    def status_counts(self) -> dict[str, int]:
        """Status → number of points."""
        return dict(Counter(s.value for s in self.status))

    # -- harmonics ----------------------------------------------------------
    def _resolve_output(self, output: str | None) -> str:
        from ..errors import ModelError

        if output is None:
            if not self.output_harmonics:
                raise ModelError("the model has no outputs" if not self.system.outputs
                                 else "no output was computed (steady_state's outputs=[])")
            return next(iter(self.output_harmonics))
        if output not in self.output_harmonics:
            self.system.output(output)  # raises with the list of outputs
            raise ModelError(f"output '{output}' was not computed (computed: {', '.join(self.output_names) or 'none'}; "
                             "see steady_state's outputs)")
        return output

    def harmonics(self, output: str | None = None) -> np.ndarray:
        """Complex harmonics k = 0…H of ``output`` (default: the first output), shape ``(B, H+1)``.

        Parameters
        ----------
        output
            Output name (default: the first).
        """
        return self.output_harmonics[self._resolve_output(output)]

    def amplitude(self, output: str | None = None, harmonic: int = 1) -> np.ndarray:
        """Amplitude of harmonic ``k`` (``2|Y_k|``; ``|Y_0|`` for k = 0), shape ``(B,)``.

        Parameters
        ----------
        output
            Output name (default: the first).
        harmonic
            Harmonic order ``k`` (0 … H; 1 is the fundamental).
        """
        Y = self._harmonic(output, harmonic)
        return np.abs(Y) * (1.0 if harmonic == 0 else 2.0)

    def phase(self, output: str | None = None, harmonic: int = 1) -> np.ndarray:
        """Phase φ of harmonic ``k`` in ``A cos(kωt + φ)``, rad, shape ``(B,)``.

        Parameters
        ----------
        output
            Output name (default: the first).
        harmonic
            Harmonic order ``k`` (0 … H; 1 is the fundamental).
        """
        return np.angle(self._harmonic(output, harmonic))

    def mean(self, output: str | None = None) -> np.ndarray:
        """Mean value (0-th harmonic), shape ``(B,)``.

        Parameters
        ----------
        output
            Output name (default: the first).
        """
        return self.harmonics(output)[:, 0].real

    def _harmonic(self, output: str | None, harmonic: int) -> np.ndarray:
        Y = self.harmonics(output)
        if not 0 <= harmonic < Y.shape[1]:
            from ..errors import SolverOptionError

            raise SolverOptionError(f"harmonic {harmonic} not available (0…{Y.shape[1] - 1})")
        return Y[:, harmonic]

    def rms(self, output: str | None = None) -> np.ndarray:
        """Root mean square over one period (Parseval on the harmonics), shape ``(B,)``.

        Parameters
        ----------
        output
            Output name (default: the first).
        """
        return _parseval_rms(self.harmonics(output))

    def peak(self, output: str | None = None, *, points: int = 1024) -> np.ndarray:
        """Largest absolute value over one period, shape ``(B,)``.

        Parameters
        ----------
        output
            Output name (default: the first).
        points
            Samples of the period rebuilt from the harmonics.
        """
        _, y = self.time_history(output, points=points)
        return np.max(np.abs(y), axis=1)

    def time_history(self, output: str | None = None, *, points: int = 256,
                     periods: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """The output over time, rebuilt from the dof harmonics.

        Parameters
        ----------
        output
            Output name (default: the first).
        points
            Samples per period.
        periods
            Length of the history in periods.

        Returns
        -------
        t : numpy.ndarray
            Times, s, shape ``(B, P)``.
        y : numpy.ndarray
            Output values, shape ``(B, P)``.
        """
        return self._history(self._resolve_output(output), points, periods, slice(None))

    def _history(self, name: str, points: int, periods: float, index: slice) -> tuple[np.ndarray, np.ndarray]:
        if self._numeric is None or self._spectrum is None:  # pragma: no cover - always set by solvers
            raise RuntimeError("time histories need the solver's model arrays")
        P = int(round(points * periods))
        theta = 2.0 * np.pi * np.arange(P) / points
        numeric = self._numeric if index == slice(None) else self._numeric.take(np.arange(len(self))[index])
        spectrum = self._spectrum if index == slice(None) else self._spectrum.take(np.arange(len(self))[index])
        w = self.frequency[index]
        Q = self.dof_harmonics[index]
        q, dq, ddq = (synthesize(Q, theta, w, d) for d in range(3))
        y, _ = output_samples(numeric, spectrum, theta, q, dq, ddq)
        idx = self.system.output_names.index(name)
        return theta[None, :] / w[:, None], y[:, idx, :]

    # -- export -------------------------------------------------------------
    def to_xarray(self) -> xarray.Dataset:
        """The result as an :class:`xarray.Dataset` with dimension ``point`` (and ``harmonic``)."""
        import xarray as xr

        H = self.dof_harmonics.shape[-1] - 1
        coords = {"point": np.arange(len(self)), "harmonic": np.arange(H + 1), "dof": list(self.system.dofs)}
        data: dict[str, Any] = {
            name: (("point", "harmonic"), Y) for name, Y in self.output_harmonics.items()
        }
        data["dof_harmonics"] = (("point", "dof", "harmonic"), self.dof_harmonics)
        data["frequency"] = ("point", self.frequency)
        data["status"] = ("point", np.array([s.value for s in self.status]))
        data["message"] = ("point", np.array(self.message))
        data["harmonics_used"] = ("point", self.harmonics_used)
        data["residual"] = ("point", self.residual)
        for k, v in self.values.items():
            data[f"param_{k}"] = ("point", v)
        if self.floquet_multipliers is not None:
            data["max_floquet_multiplier"] = ("point", np.max(np.abs(self.floquet_multipliers), axis=1))
        return xr.Dataset(data, coords=coords, attrs={"method": self.method, "model": self.system.name})

    def summary(self, index: int = 0, *, output: str | None = None, harmonics: int = 5) -> dict[str, Any]:
        """Plain-data summary of one point (used by the CLI's ``--json``).

        Parameters
        ----------
        index
            The batch point, 0 … B-1.
        output
            Output name (default: the first).
        harmonics
            Most harmonics listed (k = 1 … ``harmonics``, fewer when the solution has fewer).

        Returns
        -------
        dict
            JSON-ready values: status, frequency (rad/s), mean, harmonics (amplitude, phase in rad),
            rms, peak, parameter values and solver diagnostics.
        """
        name = self._resolve_output(output)
        Y = self.output_harmonics[name][index]
        H = min(harmonics, Y.shape[0] - 1)
        out: dict[str, Any] = {
            "output": name,
            "unit": self.system.output(name).unit,
            "method": self.method,
            "status": self.status[index].value,
            "message": self.message[index],
            "frequency_rad_s": float(self.frequency[index]),
            "mean": float(Y[0].real),
            "harmonics": [
                {
                    "k": k,
                    "amplitude": float(2 * abs(Y[k])),
                    "phase_rad": float(np.angle(Y[k])),
                    "real": float(Y[k].real),
                    "imag": float(Y[k].imag),
                }
                for k in range(1, H + 1)
            ],
            "rms": float(_parseval_rms(Y)),
            "peak": float(np.max(np.abs(self._history(name, 1024, 1.0, slice(index, index + 1))[1]))),
            "parameters": {k: float(v[index]) for k, v in self.values.items()},
            "harmonics_used": int(self.harmonics_used[index]),
            "residual": float(self.residual[index]),
        }
        if self.floquet_multipliers is not None:
            out["max_floquet_multiplier"] = float(np.max(np.abs(self.floquet_multipliers[index])))
        return out

    def plot(self, output: str | None = None, *, index: int | None = None, periods: float = 2.0,
             ax: Any = None) -> Any:
        """Time histories of one output over ``periods`` periods (up to 8 points of the batch).

        Parameters
        ----------
        output
            Output name (default: the first).
        index
            The batch point to draw (default: the first 8).
        periods
            Length drawn, periods of the fundamental.
        ax
            Matplotlib axes to draw into (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ..report.notebook import figure_axes

        name = self._resolve_output(output)
        _, ax = figure_axes(ax)
        t, y = self.time_history(name, periods=periods)
        idx = range(min(len(self), 8)) if index is None else [int(index)]
        for i in idx:
            label = ", ".join(f"{k} = {v[i]:.4g}" for k, v in self.values.items()) or f"point {i}"
            ax.plot(t[i], y[i], lw=1.3, label=f"{label} ({self.status[i].value})")
        unit = self.system.output(name).unit
        ax.set_xlabel("time (s; τ for non-dimensional models)")
        ax.set_ylabel(f"{name} ({unit})" if unit else name)
        ax.set_title(f"steady state ({self.method})", fontsize=9)
        ax.legend(fontsize=8)
        return ax

    def _repr_html_(self) -> str:
        from ..report.notebook import repr_html

        name = self.output_names[0] if self.output_names else None
        rows = [{**{k: float(v[i]) for k, v in self.values.items()}, "ω (rad/s)": float(self.frequency[i]),
                 **({f"{name} amplitude": float(2 * abs(self.output_harmonics[name][i, 1]))
                     if self.output_harmonics[name].shape[1] > 1 else None} if name is not None else {}),
                 "status": self.status[i].value} for i in range(len(self))]
        counts = ", ".join(f"{v} {k}" for k, v in self.status_counts().items())
        return repr_html(f"SteadyState ({self.method})", rows, note=f"{len(self)} points: {counts}")

    def __repr__(self) -> str:
        counts = ", ".join(f"{k}: {v}" for k, v in self.status_counts().items())
        return (
            f"SteadyState(method={self.method!r}, points={len(self)}, "
            f"harmonics≤{self.dof_harmonics.shape[-1] - 1}, outputs={list(self.output_names)}, {counts})"
        )
