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
from ..model.system import PolynomialSystem
from ._backend import kernel_tier
from .api import _evaluated, steady_state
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
    numeric, spectrum = _evaluated(system, excitation, values)  # (checks the batch; the joined result's arrays)
    B = numeric.size
    group = max(1, int(group))
    if B % group:
        raise ValueError(f"internal: a batch of {B} points is not made of groups of {group}")  # pragma: no cover
    bounds = chunk_bounds((B // group, group))
    if len(bounds) == 1:
        return _solve_part(system, excitation, values, chain, options)
    tasks = [(system, _part_excitation(excitation, lo, hi, B), _part_values(values, lo, hi, B),
              _part_chain(chain, lo, hi), _part_options(options, lo, hi)) for lo, hi in bounds]
    parts: list[Any] = [None] * len(bounds)
    run_tasks(_solve_task, tasks, client=current_client() if client is None else client,
              on_result=parts.__setitem__)
    return _join(parts, system, excitation, numeric, spectrum)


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
    arr = np.asarray(value)
    return arr[lo:hi] if arr.ndim >= 1 and arr.shape[0] == B and B > 1 else value


def _part_excitation(excitation: Excitation, lo: int, hi: int, B: int) -> Excitation:
    fields = {f: _sliced(getattr(excitation, f), lo, hi, B) for f in excitation.sweepable
              if np.asarray(getattr(excitation, f)).size == B and B > 1}
    return excitation.with_fields(**fields) if fields else excitation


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


def _pad(Q: np.ndarray, H: int) -> np.ndarray:
    if Q.shape[-1] == H + 1:
        return Q
    out = np.zeros(Q.shape[:-1] + (H + 1,), dtype=complex)
    out[..., : Q.shape[-1]] = Q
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


def _join(parts: list[SteadyState], system: PolynomialSystem, excitation: Excitation, numeric: Any,
          spectrum: Any) -> SteadyState:
    """The chunks' results as one, in order."""
    H = max(p.dof_harmonics.shape[-1] for p in parts) - 1
    first = parts[0]
    n = first.dof_harmonics.shape[1]
    if all(p.floquet_multipliers is None for p in parts):
        mu = None
    else:
        mu = np.concatenate([p.floquet_multipliers if p.floquet_multipliers is not None else
                             np.full((p.size, 2 * n), np.nan + 0j) for p in parts])
    return dataclasses.replace(
        first, excitation=excitation, values=numeric.values, frequency=spectrum.omega,
        dof_harmonics=np.concatenate([_pad(p.dof_harmonics, H) for p in parts]),
        output_harmonics={k: np.concatenate([_pad(p.output_harmonics[k], H) for p in parts])
                          for k in first.output_harmonics},
        status=np.concatenate([p.status for p in parts]), message=tuple(m for p in parts for m in p.message),
        harmonics_used=np.concatenate([np.asarray(p.harmonics_used) for p in parts]),
        residual=np.concatenate([np.asarray(p.residual) for p in parts]),
        iterations=np.concatenate([np.asarray(p.iterations) for p in parts]), floquet_multipliers=mu,
        details=_join_details(parts), _numeric=numeric, _spectrum=spectrum)
