"""Transmissibility curves: output amplitude over input amplitude across a frequency band.

The band is swept up and down by natural continuation (each point starts
from its neighbour's harmonic-balance solution, as in a measured sweep).
Where the two sweeps end on different orbits the curve has several periodic
solutions (a fold: the response jumps); those frequencies are flagged, and
so are unstable points.

Examples
--------
>>> from ofrf.model import sdof_nondimensional
>>> from ofrf.excitation import Sine
>>> curve = transmissibility(sdof_nondimensional(xi=0.25), Sine(0.2, 1.0), [0.5, 1.0, 2.0])
>>> [round(float(v), 4) for v in curve.ratio]
[1.3254, 4.1231, 0.3676]
>>> bool(curve.multiple.any())
False
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from .._limits import MAX_POINTS
from ..errors import OfrfError
from ..status import Status

if TYPE_CHECKING:  # pragma: no cover
    from ..excitation.signals import Excitation
    from ..model.system import PolynomialSystem

__all__ = ["TransmissibilityCurve", "transmissibility"]


@dataclass(frozen=True, repr=False, kw_only=True)
class TransmissibilityCurve:
    """A transmissibility curve.

    Attributes
    ----------
    frequency
        Angular frequencies, rad/s (or the model's non-dimensional Ω), ``(N,)``, ascending.
    ratio
        Output amplitude / input amplitude along the upward sweep, ``(N,)``.
    ratio_down
        The same along the downward sweep.
    status, status_down
        Point statuses of the two sweeps (object arrays).
    multiple
        ``True`` where the two sweeps found different orbits (coexisting
        periodic solutions).
    output
        Output name; ``harmonic`` the harmonic used (1 = fundamental).
    """

    frequency: np.ndarray
    ratio: np.ndarray
    ratio_down: np.ndarray
    status: np.ndarray
    status_down: np.ndarray
    multiple: np.ndarray
    output: str
    harmonic: int

    def solved(self) -> tuple[np.ndarray, np.ndarray]:
        """The upward curve with points it could not solve taken from the downward sweep.

        Returns
        -------
        ratio : numpy.ndarray
            ``(N,)``.
        ok : numpy.ndarray
            ``True`` where either sweep found a periodic solution (stable or not).
        """
        good = {Status.CONVERGED, Status.UNSTABLE}
        up = np.array([s in good for s in self.status])
        down = np.array([s in good for s in self.status_down])
        return np.where(up, self.ratio, self.ratio_down), up | down

    def area(self, *, axis: Literal["linear", "log"] = "linear") -> float:
        """Area under :meth:`solved` by the trapezoidal rule over frequency (``"log"``: over log10 frequency).

        Parameters
        ----------
        axis
            ``"linear"``: integrate over frequency (the area is in rad/s × ratio);
            ``"log"``: over ``log10`` of the frequency (decades × ratio).

        Raises
        ------
        OfrfError
            When some frequency has no periodic solution in either sweep (the
            area would be meaningless).
        """
        if axis not in ("linear", "log"):
            raise OfrfError(f"axis must be 'linear' or 'log', got {axis!r}")
        y, ok = self.solved()
        if not ok.all():
            raise OfrfError(f"no periodic solution at {int((~ok).sum())} of {ok.size} frequencies: area undefined")
        x = self.frequency if axis == "linear" else np.log10(self.frequency)
        return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))

    def peaks(self) -> list[tuple[float, float]]:
        """Local maxima ``(frequency, ratio)`` of the upward curve (interior points)."""
        y = self.ratio
        idx = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
        return [(float(self.frequency[i]), float(y[i])) for i in idx]

    @property
    def unstable(self) -> np.ndarray:
        """``True`` where the upward sweep's orbit is unstable."""
        return self.status == Status.UNSTABLE

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (areas ``None`` where undefined)."""
        _, ok = self.solved()
        return {"output": self.output, "harmonic": self.harmonic, "frequency": self.frequency.tolist(),
                "ratio": self.ratio.tolist(), "ratio_down": self.ratio_down.tolist(),
                "status": [s.value for s in self.status], "status_down": [s.value for s in self.status_down],
                "multiple": self.multiple.tolist(),
                "area_linear": self.area() if ok.all() else None,
                "area_log": self.area(axis="log") if ok.all() else None}

    def to_xarray(self) -> Any:
        """The curve as an :class:`xarray.Dataset` over ``frequency``.

        Variables ``ratio``, ``ratio_down`` (float), ``status``, ``status_down`` (strings) and
        ``multiple`` (bool); attributes ``output`` and ``harmonic``.
        """
        import xarray as xr

        return xr.Dataset(
            {"ratio": ("frequency", self.ratio), "ratio_down": ("frequency", self.ratio_down),
             "status": ("frequency", np.array([s.value for s in self.status])),
             "status_down": ("frequency", np.array([s.value for s in self.status_down])),
             "multiple": ("frequency", np.asarray(self.multiple, dtype=bool))},
            coords={"frequency": self.frequency}, attrs={"output": self.output, "harmonic": self.harmonic})

    def plot(self, *, ax: Any = None, label: str | None = None, xlabel: str = "frequency (rad/s or Ω)",
             ylabel: str | None = None) -> Any:
        """Draw the curve on log–log axes: unstable orbits as crosses, the downward sweep dotted where it
        differs, ticks on the axis where no periodic solution was found.

        Parameters
        ----------
        ax
            Matplotlib axes to draw into (default: a new figure).
        label
            Legend label (default: the output name).
        xlabel, ylabel
            Axis labels (with units).

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ..report.notebook import figure_axes

        _, ax = figure_axes(ax)
        good = {Status.CONVERGED, Status.UNSTABLE}
        solved = np.array([s in good for s in self.status])
        line, = ax.loglog(np.where(solved, self.frequency, np.nan), np.where(solved, self.ratio, np.nan),
                          label=label or self.output, lw=1.4)
        colour = line.get_color()
        if self.unstable.any():
            ax.loglog(self.frequency[self.unstable], self.ratio[self.unstable], "x", color=colour, ms=4)
        if self.multiple.any() or not solved.all():
            down = np.array([s in good for s in self.status_down])
            ax.loglog(np.where(down, self.frequency, np.nan), np.where(down, self.ratio_down, np.nan), ":",
                      color=colour, lw=1.0)
        if not solved.all():
            ax.plot(self.frequency[~solved], np.full((~solved).sum(), ax.get_ylim()[0]), "|", color=colour, ms=8,
                    clip_on=False)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel or f"{self.output} amplitude / input amplitude")
        ax.legend(fontsize=8)
        return ax

    def _repr_html_(self) -> str:
        from ..report.notebook import repr_html

        _, ok = self.solved()
        rows = [{"peak frequency": f, "peak ratio": r} for f, r in self.peaks()]
        note = (f"{self.output}, {self.frequency.size} frequencies [{self.frequency[0]:.4g}, "
                f"{self.frequency[-1]:.4g}]; unstable {int(self.unstable.sum())}, coexisting solutions "
                f"{int(self.multiple.sum())}, unsolved {int((~ok).sum())}")
        return repr_html("TransmissibilityCurve", rows, note=note)

    def __repr__(self) -> str:
        return (f"TransmissibilityCurve({self.output}, {self.frequency.size} points, "
                f"multiple solutions at {int(self.multiple.sum())}, unstable {int(self.unstable.sum())})")


def transmissibility(
    system: PolynomialSystem,
    excitation: Excitation,
    frequencies: Sequence[float] | np.ndarray | None = None,
    *,
    output: str | None = None,
    harmonic: int = 1,
    rtol: float = 1e-3,
    **options: Any,
) -> TransmissibilityCurve:
    """Transmissibility of one output over a frequency band.

    Parameters
    ----------
    system
        The model.
    excitation
        A :class:`~ofrf.excitation.Sine` or :class:`~ofrf.excitation.BaseSine`
        (its frequency is replaced by the band).
    frequencies
        Angular frequencies (rad/s, or Ω for a non-dimensional model);
        default 200 log-spaced values over [0.1, 10].
    output
        Output name (default: the first).
    harmonic
        Harmonic of the output (1 = fundamental).
    rtol
        Relative difference above which the up and down sweeps count as
        different orbits.
    **options
        Harmonic-balance options.

    Returns
    -------
    TransmissibilityCurve
    """
    from ..excitation.signals import Sine
    from .api import steady_state

    if not isinstance(excitation, Sine):
        raise OfrfError("transmissibility needs a single-tone excitation (Sine or BaseSine)")
    amp = np.asarray(excitation.amplitude, dtype=float).reshape(-1)
    if amp.size != 1 or amp[0] <= 0:
        raise OfrfError("transmissibility needs one positive input amplitude")
    if frequencies is not None and not isinstance(frequencies, np.ndarray) and len(frequencies) > MAX_POINTS:
        raise OfrfError(f"frequencies: {len(frequencies)} values; at most {MAX_POINTS}")
    w = np.geomspace(0.1, 10.0, 200) if frequencies is None else np.asarray(frequencies, dtype=float).reshape(-1)
    if w.size > MAX_POINTS:
        raise OfrfError(f"frequencies: {w.size} values; at most {MAX_POINTS}")
    if w.size < 2 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise OfrfError("frequencies: at least two positive, finite values are needed")
    w = np.sort(w)
    output = system.output(output).name
    chain = np.ones(w.size, dtype=bool)
    chain[0] = False
    up = steady_state(system, excitation.with_fields(frequency=w), chain=chain, **options)
    down = steady_state(system, excitation.with_fields(frequency=w[::-1].copy()), chain=chain, **options)
    r_up = up.amplitude(output, harmonic) / amp[0]
    r_dn = down.amplitude(output, harmonic)[::-1] / amp[0]
    st_dn = down.status[::-1]
    both = (up.status == Status.CONVERGED) | (up.status == Status.UNSTABLE)
    both &= (st_dn == Status.CONVERGED) | (st_dn == Status.UNSTABLE)
    multiple = both & (np.abs(r_up - r_dn) > rtol * np.maximum(np.abs(r_up), np.abs(r_dn)))
    return TransmissibilityCurve(frequency=w, ratio=r_up, ratio_down=r_dn, status=up.status, status_down=st_dn,
                                 multiple=multiple, output=output, harmonic=int(harmonic))
