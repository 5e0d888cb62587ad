"""Periodic excitations: force sine, base-displacement sine, multitone.

An excitation resolves, for a batch of model points, to an
:class:`InputSpectrum`: the fundamental angular frequency ``ω`` (rad/s) and the
two-sided complex Fourier coefficients ``U_k`` of each input,
``u(t) = Σ_{k=-K..K} U_k e^{jkωt}``, ``U_{-k} = conj(U_k)``. Phases follow the
thesis: a sine ``A sin(ωt + φ)`` has ``U_1 = A e^{jφ}/(2j)``.

Amplitude and frequency fields accept scalars or 1-D arrays (a batch); arrays
broadcast against the parameter batch of the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from fractions import Fraction
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from .._arrays import as_batch_array
from ..errors import ExcitationError

if TYPE_CHECKING:  # pragma: no cover
    from ..model.numeric import NumericSystem
    from ..model.system import PolynomialSystem

__all__ = ["Excitation", "Sine", "BaseSine", "Multitone", "InputSpectrum"]


@dataclass(frozen=True)
class InputSpectrum:
    """Harmonic content of the inputs for a batch (plain data).

    What the solvers derive from it (the inputs' derivatives and samples, the generalised forcing of the
    dofs) is in :mod:`ofrf.solve.forcing`.

    Attributes
    ----------
    omega
        Fundamental angular frequency, rad/s, shape ``(B,)``.
    U
        Two-sided complex coefficients of every input for k = 0…K, shape
        ``(B, m, K+1)``.
    """

    omega: np.ndarray
    U: np.ndarray

    @property
    def size(self) -> int:
        """Batch size ``B``."""
        return int(self.omega.shape[0])

    @property
    def max_harmonic(self) -> int:
        """Highest harmonic ``K`` present in the input."""
        return self.U.shape[-1] - 1

    def take(self, index: np.ndarray) -> InputSpectrum:
        """The spectrum of a subset of the batch.

        Parameters
        ----------
        index
            Integer indices or boolean mask into the batch axis (``B``).
        """
        return InputSpectrum(self.omega[index], self.U[index])

    def scaled(self, factor: np.ndarray) -> InputSpectrum:
        """Inputs multiplied by ``factor`` (shape ``(B,)``).

        Parameters
        ----------
        factor
            Scale factor per batch point, shape ``(B,)``.
        """
        return InputSpectrum(self.omega, self.U * np.asarray(factor)[:, None, None])


class Excitation:
    """Base class of periodic excitations."""

    input: str | None

    def spectrum(self, numeric: NumericSystem) -> InputSpectrum:
        """Resolve to an :class:`InputSpectrum` for the batch of ``numeric``.

        The batch sizes of the excitation and of ``numeric`` must be equal or 1.

        Parameters
        ----------
        numeric
            Evaluated model arrays for a batch of parameter points.
        """
        raise NotImplementedError

    @property
    def size(self) -> int:
        """Batch size of the excitation's own array fields (1 for scalars)."""
        return 1

    @property
    def sweepable(self) -> tuple[str, ...]:
        """Fields a sweep may vary."""
        return ()

    def with_fields(self, **changes: Any) -> Excitation:
        """A copy with some fields replaced (``amplitude=…``, ``frequency=…``).

        Parameters
        ----------
        **changes
            Field name → new value; only the fields in :attr:`sweepable`.

        Raises
        ------
        ExcitationError
            For a field that is not sweepable.
        """
        allowed = self.sweepable
        for k in changes:
            if k not in allowed:
                raise ExcitationError(
                    f"{type(self).__name__} has no sweepable field '{k}' (fields: {', '.join(allowed) or 'none'})"
                )
        return replace(self, **changes)

    def check(self, system: PolynomialSystem) -> None:
        """Raise :class:`ExcitationError` if the excitation does not fit ``system``.

        Parameters
        ----------
        system
            The model to be excited.
        """
        self._input_index(system)

    def _input_index(self, system: PolynomialSystem) -> int:
        if self.input is None:
            if len(system.inputs) != 1:
                raise ExcitationError(
                    f"the model has {len(system.inputs)} inputs ({', '.join(system.input_names)}); "
                    "name the one to excite with input="
                )
            return 0
        for i, u in enumerate(system.inputs):
            if u.name == self.input:
                return i
        raise ExcitationError(f"unknown input '{self.input}' (inputs: {', '.join(system.input_names)})")


def _batch_field(value: Any, name: str, *, positive: bool = False, nonnegative: bool = False) -> np.ndarray:
    a = as_batch_array(value, name, ExcitationError)
    if positive and not np.all(a > 0):
        raise ExcitationError(f"{name} must be positive, got {a[~(a > 0)][0]:g}")
    if nonnegative and not np.all(a >= 0):
        raise ExcitationError(f"{name} must be non-negative, got {a[~(a >= 0)][0]:g}")
    return a


def _broadcast_sizes(*sizes: int) -> int:
    out = 1
    for s in sizes:
        if s != 1:
            if out not in (1, s):
                raise ExcitationError(f"batch sizes {out} and {s} do not match")
            out = s
    return out


def _expand(a: np.ndarray, B: int) -> np.ndarray:
    return np.broadcast_to(a, (B,)) if a.size == 1 else a


@dataclass(frozen=True)
class Sine(Excitation):
    """``u(t) = amplitude · sin(frequency · t + phase)`` on one input.

    Parameters
    ----------
    amplitude
        Amplitude of ``u`` (unit of the input: N for a force, m for a
        displacement input), scalar or shape ``(B,)``.
    frequency
        Angular frequency, rad/s, scalar or shape ``(B,)``.
    phase
        Phase, rad.
    input
        Name of the excited input (default: the model's only input).
    """

    amplitude: Any
    frequency: Any
    phase: float = 0.0
    input: str | None = None

    def __post_init__(self) -> None:
        _batch_field(self.amplitude, "amplitude", nonnegative=True)
        _batch_field(self.frequency, "frequency", positive=True)
        if not math.isfinite(float(self.phase)):
            raise ExcitationError("phase must be finite")

    @property
    def sweepable(self) -> tuple[str, ...]:
        """Fields a sweep may vary: ``amplitude``, ``frequency``, ``phase``."""
        return ("amplitude", "frequency", "phase")

    @property
    def size(self) -> int:
        """Batch size of ``amplitude`` and ``frequency`` broadcast together (1 for scalars)."""
        return _broadcast_sizes(
            _batch_field(self.amplitude, "amplitude").size, _batch_field(self.frequency, "frequency").size
        )

    def _amplitude_scale(self, numeric: NumericSystem, omega: np.ndarray) -> np.ndarray | None:
        """Factor on the amplitude per point, shape ``(B,)``; ``None`` for none."""
        return None

    def spectrum(self, numeric: NumericSystem) -> InputSpectrum:
        """Resolve to an :class:`InputSpectrum` with the first harmonic only (``K = 1``).

        Parameters
        ----------
        numeric
            Evaluated model arrays; its batch size and the excitation's must be equal or 1.
        """
        i = self._input_index(numeric.system)
        B = _broadcast_sizes(numeric.size, self.size)
        amp = _expand(_batch_field(self.amplitude, "amplitude"), B)
        omega = _expand(_batch_field(self.frequency, "frequency"), B).astype(float)
        scale = self._amplitude_scale(numeric, omega)
        if scale is not None:
            amp = amp * scale
        U = np.zeros((B, len(numeric.system.inputs), 2), dtype=complex)
        U[:, i, 1] = amp * (np.exp(1j * float(self.phase)) / 2j)
        return InputSpectrum(np.array(omega, dtype=float), U)


@dataclass(frozen=True)
class BaseSine(Sine):
    """Base (or road) displacement ``x_b(t) = amplitude · sin(frequency · t + phase)``.

    The model's input must be a displacement input; the force it induces
    follows from the model (for the quarter car ``-m ẍ_b``, amplitude
    ``m·Yb·ω²``).

    Parameters
    ----------
    amplitude
        Base displacement amplitude ``Yb``, m.
    frequency
        Angular frequency ``ω``, rad/s.
    phase
        Phase, rad.
    convention
        ``"physical"`` (default): ``x_b`` is exactly the sine above.
        ``"thesis"``: reproduce the thesis's forcing ``m·Yb·ω0²`` (ω0 the
        lowest undamped natural frequency of the model) by scaling the base
        displacement amplitude by ``(ω0/ω)²``.
    input
        Name of the excited input (default: the model's only input).
    """

    convention: Literal["physical", "thesis"] = "physical"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.convention not in ("physical", "thesis"):
            raise ExcitationError(f"convention must be 'physical' or 'thesis', got {self.convention!r}")

    def check(self, system: PolynomialSystem) -> None:
        """Raise :class:`ExcitationError` unless the excited input of ``system`` is a displacement input.

        Parameters
        ----------
        system
            The model to be excited.
        """
        i = self._input_index(system)
        u = system.inputs[i]
        if u.kind != "displacement":
            raise ExcitationError(
                f"BaseSine needs a displacement input; input '{u.name}' of the model is a {u.kind} input (use Sine)"
            )

    def _amplitude_scale(self, numeric: NumericSystem, omega: np.ndarray) -> np.ndarray | None:
        self.check(numeric.system)
        if self.convention == "physical":
            return None
        w0 = numeric.natural_frequencies()[:, 0]
        return (w0 / omega) ** 2


@dataclass(frozen=True)
class Multitone(Excitation):
    """``u(t) = Σ_i A_i sin(ω_i t + φ_i)`` with commensurate frequencies.

    The frequencies must be integer multiples of a common fundamental (found
    exactly from their ratios, which must be rationals with denominators up
    to 1000); the steady state is then periodic with that fundamental.

    Parameters
    ----------
    amplitudes
        Amplitudes ``A_i``, shape ``(T,)``.
    frequencies
        Angular frequencies ``ω_i``, rad/s, shape ``(T,)``, distinct.
    phases
        Phases ``φ_i`` (rad), default zeros.
    input
        Name of the excited input (default: the model's only input).
    """

    amplitudes: Any
    frequencies: Any
    phases: Any = None
    input: str | None = None

    def __post_init__(self) -> None:
        amps = _batch_field(self.amplitudes, "amplitudes", nonnegative=True)
        freqs = _batch_field(self.frequencies, "frequencies", positive=True)
        if amps.size != freqs.size:
            raise ExcitationError(f"{amps.size} amplitudes for {freqs.size} frequencies")
        phases = np.zeros_like(freqs) if self.phases is None else _batch_field(self.phases, "phases")
        if phases.size != freqs.size:
            raise ExcitationError(f"{phases.size} phases for {freqs.size} frequencies")
        if np.unique(freqs).size != freqs.size:
            raise ExcitationError("frequencies must be distinct")
        object.__setattr__(self, "amplitudes", tuple(amps.tolist()))
        object.__setattr__(self, "frequencies", tuple(freqs.tolist()))
        object.__setattr__(self, "phases", tuple(phases.tolist()))
        self.fundamental_and_multiples()

    def fundamental_and_multiples(self) -> tuple[float, tuple[int, ...]]:
        """Common fundamental ω (rad/s) and the integer multiple of each tone."""
        freqs = np.asarray(self.frequencies)
        base = freqs.min()
        ratios = [Fraction(float(f / base)).limit_denominator(1000) for f in freqs]
        for f, r in zip(freqs, ratios):
            if abs(float(r) * base - f) > 1e-9 * f:
                raise ExcitationError(
                    f"frequencies are not commensurate (ratio {f / base:.12g} is not a rational with denominator "
                    "≤ 1000): the response is not periodic"
                )
        den = math.lcm(*[r.denominator for r in ratios])
        multiples = tuple(int(r * den) for r in ratios)
        if max(multiples) > 1000:
            raise ExcitationError(
                f"frequencies need a common fundamental {base / den:.6g} rad/s with multiples up to "
                f"{max(multiples)} (> 1000): too long a period for harmonic balance"
            )
        return float(base / den), multiples

    def spectrum(self, numeric: NumericSystem) -> InputSpectrum:
        """Resolve to an :class:`InputSpectrum` at the common fundamental (``K`` = largest multiple).

        Parameters
        ----------
        numeric
            Evaluated model arrays for a batch of ``B`` parameter points (the same tones for each).
        """
        i = self._input_index(numeric.system)
        w, multiples = self.fundamental_and_multiples()
        B = numeric.size
        U = np.zeros((B, len(numeric.system.inputs), max(multiples) + 1), dtype=complex)
        for a, k, ph in zip(self.amplitudes, multiples, self.phases):
            U[:, i, k] += a * np.exp(1j * ph) / 2j
        return InputSpectrum(np.full(B, w), U)


def excitation_fields(exc: Excitation) -> dict[str, Any]:
    """The excitation as a plain dictionary (for reports and JSON)."""
    out: dict[str, Any] = {"type": type(exc).__name__}
    for f in fields(exc):  # type: ignore[arg-type]
        v = getattr(exc, f.name)
        if isinstance(v, np.ndarray):
            v = v.tolist()
        out[f.name] = v
    return out
