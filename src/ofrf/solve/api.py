"""One entry point for every steady-state method: :func:`steady_state`."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, Union

import numpy as np

from .._threads import kernel_threads
from ..errors import ExcitationError, ModelError, SolverOptionError
from ..excitation.signals import Excitation, InputSpectrum
from ..model.numeric import NumericSystem
from ..model.system import PolynomialSystem
from ._run import Problem, run_strategy
from .harmonic_balance import HarmonicBalance
from .method import SteadyStateMethod
from .resolve import resolve
from .result import SteadyState
from .time_domain import TimeDomain

__all__ = ["steady_state", "Method", "make_method"]

#: a method name, or a configured strategy object (:class:`HarmonicBalance`, :class:`TimeDomain` or any other
#: :class:`~ofrf.solve.method.SteadyStateMethod`)
Method = Union[str, SteadyStateMethod]

_METHODS: dict[str, type] = {
    "hb": HarmonicBalance,
    "harmonic_balance": HarmonicBalance,
    "time": TimeDomain,
    "time_domain": TimeDomain,
}


def make_method(method: Method, options: Mapping[str, Any] | None = None) -> SteadyStateMethod:
    """Build the strategy object from a method name and options.

    Parameters
    ----------
    method
        ``"hb"``/``"harmonic_balance"``, ``"time"``/``"time_domain"``, or a ready strategy object
        (:class:`HarmonicBalance`, :class:`TimeDomain` or another
        :class:`~ofrf.solve.method.SteadyStateMethod`; returned as it is).
    options
        Fields of the method's dataclass (e.g. ``harmonics``); must be empty for a ready object.

    Returns
    -------
    SteadyStateMethod
        A :class:`HarmonicBalance` or :class:`TimeDomain` for a name.

    Raises
    ------
    SolverOptionError
        Unknown method, unknown option or invalid option value.
    """
    options = dict(options or {})
    if isinstance(method, SteadyStateMethod) and not isinstance(method, (str, type)):
        if options:
            raise SolverOptionError(
                f"options {', '.join(sorted(options))} given next to a {type(method).__name__} object; "
                "set them on the object"
            )
        return method
    if not isinstance(method, str) or method not in _METHODS:
        raise SolverOptionError(f"unknown method {method!r} (methods: hb, time)")
    cls = _METHODS[method]
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(options) - known)
    if unknown:
        raise SolverOptionError(
            f"unknown option '{unknown[0]}' for method '{method}' (options: {', '.join(sorted(known))})"
        )
    return cls(**options)


def _selected_outputs(system: PolynomialSystem, outputs: Sequence[str] | None) -> tuple[tuple[str, ...], Any]:
    """The names and model indices of the outputs to compute (``None``: all, index ``None``).

    Raises
    ------
    ModelError
        An output the model does not have, or ``outputs`` not a sequence of names.
    """
    if outputs is None:
        return system.output_names, None
    if isinstance(outputs, str) or not hasattr(outputs, "__iter__") or not all(isinstance(o, str) for o in outputs):
        raise ModelError(f"outputs must be a list of output names, got {outputs!r}")
    names = tuple(dict.fromkeys(outputs))  # (in the order given, once each)
    for name in names:
        system.output(name)  # raises with the model's outputs
    return names, [system.output_names.index(name) for name in names]


def steady_state(
    system: PolynomialSystem,
    excitation: Excitation,
    *,
    method: Method = "hb",
    values: Mapping[str, Any] | None = None,
    initial: SteadyState | np.ndarray | None = None,
    chain: np.ndarray | None = None,
    outputs: Sequence[str] | None = None,
    response: str = "hb",
    objective: str | None = None,
    threads: int | None = None,
    **options: Any,
) -> SteadyState:
    """Periodic steady state of ``system`` under ``excitation``.

    Parameters
    ----------
    system
        The model.
    excitation
        A periodic excitation (:class:`~ofrf.excitation.Sine`,
        :class:`~ofrf.excitation.BaseSine`, :class:`~ofrf.excitation.Multitone`);
        its amplitude/frequency may be arrays (a batch).
    method
        ``"hb"`` (harmonic balance, default), ``"time"`` (time integration), or
        a configured :class:`HarmonicBalance` / :class:`TimeDomain` object (or
        any :class:`~ofrf.solve.method.SteadyStateMethod`).
    values
        Parameter overrides, scalars or 1-D arrays of one common length ``B``
        (a batch of parameter points).
    initial
        Starting guess: an earlier :class:`SteadyState` of the same batch or
        complex dof harmonics of shape ``(B, n, H+1)``. HB starts Newton from
        it; the time domain starts on that orbit.
    chain
        Boolean per point, shape ``(B,)``: ``True`` lets harmonic balance
        start point ``b`` from the solution of point ``b-1`` (natural
        continuation; :func:`~ofrf.solve.sweep.sweep` sets it along the last
        grid axis). Ignored by the time domain.
    outputs
        Names of the outputs whose harmonics are computed (default: every
        output of the model). The dof harmonics are always computed; an
        output left out is not in the result, and its cost (its terms, and
        for the time domain the accelerations) is saved.
    response
        Which periodic orbit each point returns (harmonic balance only; see
        :mod:`ofrf.solve.resolve`): ``"hb"`` (default: HB from its own start,
        seeded by the time domain from rest where that fails), ``"from-rest"``
        (the orbit reached from static equilibrium), ``"stable"`` (every
        distinct stable orbit found from a batch of starts, in
        ``details["stable_orbits"]``; the HB orbit if stable, else the one
        from rest, else the first found) or ``"worst-stable"`` (the stable
        orbit with the largest first-harmonic amplitude of ``objective``).
    objective
        Output ranked by ``response="worst-stable"`` (default: the first output computed).
    threads
        threads of the compiled kernels (default: chosen by the batch size and the cores free right
        now, see :func:`ofrf._threads.choose_threads`; the ``OFRF_THREADS`` environment variable sets it
        for every call).
    **options
        Options of the method (see :class:`HarmonicBalance`,
        :class:`TimeDomain`), e.g. ``harmonics=9`` or ``steps_per_period=256``.

    Returns
    -------
    SteadyState
        Batch of ``B`` results, each with a status and a message.

    Raises
    ------
    OfrfError
        For bad input (unknown parameter or option, excitation that does not
        fit the model, ...). Numerical trouble at a point is never raised: it
        is that point's status.

    Examples
    --------
    >>> from ofrf.model import quarter_car_1dof
    >>> from ofrf.excitation import BaseSine
    >>> res = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6))
    >>> round(float(res.amplitude("transmitted_force")[0]), 1)
    2146.8
    """
    strategy = make_method(method, options)
    numeric, spectrum = _evaluated(system, excitation, values)
    init = _initial_harmonics(initial, numeric)
    if chain is not None:
        chain = np.asarray(chain, dtype=bool).reshape(-1)
        if chain.size != numeric.size:
            raise SolverOptionError(f"chain must have one entry per point ({numeric.size}), got {chain.size}")
    names, index = _selected_outputs(system, outputs)
    problem = Problem(system=system, excitation=excitation, numeric=numeric, spectrum=spectrum, names=names,
                      index=index)
    plain = response == "hb" and not (isinstance(strategy, HarmonicBalance)
                                      and (strategy.time_seed or strategy.neighbour_seed))
    if not plain and not isinstance(strategy, HarmonicBalance):
        raise SolverOptionError(f"response={response!r} needs harmonic balance (method='hb'), got {strategy.name!r}")
    with kernel_threads(numeric.size, threads=threads):
        if plain:
            return run_strategy(strategy, problem, init=init, chain=chain)
        return resolve(strategy, problem, init=init, chain=chain, response=response, objective=objective)


def _evaluated(system: PolynomialSystem, excitation: Excitation,
               values: Mapping[str, Any] | None) -> tuple[NumericSystem, InputSpectrum]:
    """The model arrays and the input spectrum of the batch (a single parameter point repeated for a batch of
    excitations).

    Raises
    ------
    ExcitationError
        Not an excitation, one that does not fit the model, or batch sizes that differ.
    """
    if not isinstance(excitation, Excitation):
        raise ExcitationError(f"excitation must be a Sine, BaseSine or Multitone, got {type(excitation).__name__}")
    excitation.check(system)
    numeric = system.numeric(values)
    size = excitation.size
    if numeric.size == 1 and size > 1:
        numeric = numeric.take(np.zeros(size, dtype=int))
    elif size not in (1, numeric.size):
        raise ExcitationError(f"excitation batch of {size} does not match {numeric.size} parameter points")
    return numeric, excitation.spectrum(numeric)


def _initial_harmonics(initial: SteadyState | np.ndarray | None, numeric: NumericSystem) -> np.ndarray | None:
    """The starting complex dof harmonics ``(B, n, H+1)`` of ``initial`` (``None`` for none).

    Raises
    ------
    SolverOptionError
        Harmonics of another shape.
    """
    if initial is None:
        return None
    init = initial.dof_harmonics if isinstance(initial, SteadyState) else np.asarray(initial)
    if init.ndim != 3 or init.shape[:2] != (numeric.size, numeric.n):
        raise SolverOptionError(
            f"initial must hold harmonics of shape ({numeric.size}, {numeric.n}, H+1), got {init.shape}"
        )
    return init
