"""Large batches of steady states in chunks: in this process one after the other, or on a cluster's workers.

A design's fits and checks solve batches of up to thousands of points. :func:`steady_state_chunked` splits
such a batch into the chunks of :func:`~ofrf.solve.sweep.chunk_bounds` (whole groups of chained points: a
group is never split), solves each chunk with :func:`~ofrf.solve.steady_state` on the compiled kernels and
joins the chunks in order, harmonics padded with zeros to the largest count (a point's harmonics above its
own truncation order are zero in its solution). The chunks depend on the batch alone, never on where they
run, so a batch gives the same numbers bit for bit in this process and on a ``dask.distributed`` cluster:
the one :func:`ofrf.compute.cluster` opened around the call, or the ``client`` given.

A chunk is a batch of its own: with ``harmonics="auto"`` harmonic balance chooses the truncation order per
chunk, so a point's numbers may differ from those of one unsplit call in the last bits (the truncation
criterion holds for both).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..compute import current_client, run_tasks
from ..excitation.signals import Excitation
from ..model.numeric import batch_values
from ..model.system import PolynomialSystem
from ._backend import kernel_tier
from .api import _evaluated, steady_state
from .resolve import _combine
from .result import SteadyState
from .sweep import chunk_bounds

__all__ = ["steady_state_chunked"]


def steady_state_chunked(system: PolynomialSystem, excitation: Excitation, *, values: Mapping[str, Any] | None = None,
                         chain: np.ndarray | None = None, group: int = 1, client: Any = None,
                         **options: Any) -> SteadyState:
    """:func:`~ofrf.solve.steady_state` of a batch, solved in chunks of whole ``group``\\ s (see the module).

    Parameters
    ----------
    system, excitation, values, chain
        As for :func:`~ofrf.solve.steady_state` (the batch size ``B`` is a multiple of ``group``).
    group
        Consecutive points that stay in one chunk (a chain of continuation along a band, say).
    client
        A ``dask.distributed`` client to run the chunks on (default: the cluster open around the call, see
        :func:`ofrf.compute.current_client`; none: this process).
    **options
        Further options of :func:`~ofrf.solve.steady_state` (``initial`` as harmonics ``(B, n, H+1)``).

    Returns
    -------
    SteadyState
        The whole batch in order; ``details`` joined per key (per-point arrays concatenated, timings summed).
    """
    B = max(batch_values(system, values)[1], excitation.size)  # (the model is evaluated only for a split)
    group = max(1, int(group))
    bounds = chunk_bounds((B // group, group)) if B % group == 0 else [(0, B)]
    if len(bounds) == 1:
        return _solve_part(system, excitation, values, chain, options)
    numeric, spectrum = _evaluated(system, excitation, values)  # (checks the batch; the joined result's arrays)
    tasks = [(system, _part_excitation(excitation, lo, hi, B), _part_values(values, lo, hi, B),
              _part_chain(chain, lo, hi), _part_options(options, lo, hi)) for lo, hi in bounds]
    parts: list[Any] = [None] * len(bounds)
    run_tasks(_solve_task, tasks, client=current_client() if client is None else client,
              on_result=parts.__setitem__)
    return _join(parts, bounds, excitation, numeric, spectrum)


def _solve_part(system: PolynomialSystem, excitation: Excitation, values: Mapping[str, Any] | None,
                chain: np.ndarray | None, options: Mapping[str, Any]) -> SteadyState:
    """One chunk on the compiled kernels (its numbers must not depend on the process that ran it)."""
    with kernel_tier("compiled"):
        return steady_state(system, excitation, values=values, chain=chain, **options)


def _solve_task(system: PolynomialSystem, excitation: Excitation, values: Mapping[str, Any] | None,
                chain: np.ndarray | None, options: Mapping[str, Any]) -> SteadyState:
    """:func:`_solve_part` without the chunk's model arrays (the joined result gets the whole batch's)."""
    res = _solve_part(system, excitation, values, chain, options)
    return dataclasses.replace(res, _numeric=None, _spectrum=None)


def _sliced(value: Any, lo: int, hi: int, B: int) -> Any:
    """Rows ``lo:hi`` of a per-point array of the batch (``B > 1``); anything else (a scalar) as it is."""
    arr = np.asarray(value)
    return arr[lo:hi] if arr.ndim >= 1 and arr.shape[0] == B else value


def _part_excitation(excitation: Excitation, lo: int, hi: int, B: int) -> Excitation:
    fields = {f: np.asarray(getattr(excitation, f)) for f in excitation.sweepable}
    return excitation.with_fields(**{f: v[lo:hi] for f, v in fields.items() if v.size == B})


def _part_values(values: Mapping[str, Any] | None, lo: int, hi: int, B: int) -> dict[str, Any] | None:
    return None if values is None else {k: _sliced(v, lo, hi, B) for k, v in values.items()}


def _part_chain(chain: np.ndarray | None, lo: int, hi: int) -> np.ndarray | None:
    if chain is None:
        return None
    part = np.array(chain[lo:hi], dtype=bool)
    part[0] = False  # (a chunk starts its own chain)
    return part


def _part_options(options: Mapping[str, Any], lo: int, hi: int) -> dict[str, Any]:
    out = dict(options)
    init = out.get("initial")
    if init is not None:
        out["initial"] = np.asarray(init.dof_harmonics if isinstance(init, SteadyState) else init)[lo:hi]
    return out


def _join_details(parts: list[SteadyState]) -> dict[str, Any]:
    """Per key: per-point arrays and tuples concatenated, numbers (timings) summed, else one value if all
    chunks agree, else the chunks' values in a tuple."""
    out: dict[str, Any] = {}
    for key in parts[0].details:
        vals = [p.details.get(key) for p in parts]
        sizes = [p.size for p in parts]
        if all(isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == n for v, n in zip(vals, sizes)) and \
                len({v.shape[1:] for v in vals}) == 1:
            out[key] = np.concatenate(vals)
        elif all(isinstance(v, tuple) and len(v) == n for v, n in zip(vals, sizes)):
            out[key] = tuple(x for v in vals for x in v)
        elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            out[key] = sum(vals)
        elif all(isinstance(v, str) and v == vals[0] for v in vals):
            out[key] = vals[0]
        else:
            out[key] = tuple(vals)
    return out


def _join(parts: list[SteadyState], bounds: list[tuple[int, int]], excitation: Excitation, numeric: Any,
          spectrum: Any) -> SteadyState:
    """The chunks' results as one, in order (:func:`~ofrf.solve.resolve._combine`, with the whole batch's
    excitation and arrays, and no multipliers where no chunk has any)."""
    B = numeric.size
    pieces = [(p, np.arange(p.size), np.arange(lo, hi)) for p, (lo, hi) in zip(parts, bounds)]
    out = _combine(B, pieces, [""] * B, _join_details(parts))
    mu = None if all(p.floquet_multipliers is None for p in parts) else out.floquet_multipliers
    return dataclasses.replace(out, excitation=excitation, values=numeric.values, frequency=spectrum.omega,
                               floquet_multipliers=mu, _numeric=numeric, _spectrum=spectrum)
