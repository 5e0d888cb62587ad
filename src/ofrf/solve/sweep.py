"""Batched sweeps over parameters, amplitudes and frequencies → :class:`xarray.Dataset`."""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._input import NumberSyntaxError, number_or_reason
from .._limits import MAX_POINTS, check_cost
from ..compute import Compute, cluster, current_client, run_tasks
from ..errors import OfrfError, SolverOptionError
from ..excitation.signals import Excitation, excitation_fields
from ..model.system import PolynomialSystem
from ._backend import kernel_tier
from .api import Method, make_method, steady_state
from .method import SteadyStateMethod

__all__ = ["sweep", "grid_axis", "chunk_bounds", "chunk_arrays", "write_netcdf", "read_netcdf"]


def grid_axis(spec: str, max_count: int = MAX_POINTS) -> tuple[str, np.ndarray]:
    """Parse a grid axis ``name=start:stop:count`` (inclusive linspace) or ``name=v1,v2,…``.

    Parameters
    ----------
    spec
        The axis text; values in the unit of the named parameter or excitation field.
    max_count
        Largest ``count`` accepted.

    Returns
    -------
    name : str
        Axis name.
    values : numpy.ndarray
        Axis values, shape ``(count,)``.

    Raises
    ------
    OfrfError
        For malformed text, a count below 1 or non-finite values.

    Examples
    --------
    >>> name, values = grid_axis("a=0:4000:5")
    >>> name, values.tolist()
    ('a', [0.0, 1000.0, 2000.0, 3000.0, 4000.0])
    """
    if "=" not in spec:
        raise OfrfError(f"grid '{spec}': expected name=start:stop:count or name=v1,v2,...")
    name, _, rhs = spec.partition("=")
    name = name.strip()
    rhs = rhs.strip()
    bad = f"grid '{spec[:80]}': expected name=start:stop:count or name=v1,v2,... with plain decimal numbers"
    try:
        if ":" in rhs:
            parts = rhs.split(":")
            if len(parts) != 3:
                raise NumberSyntaxError
            start, stop = number_or_reason(parts[0]), number_or_reason(parts[1])
            c = parts[2].strip()
            if not (c.isascii() and c.isdigit()) or len(c) > 18:
                raise NumberSyntaxError
            count = int(c)
        else:
            values = np.array([number_or_reason(v) for v in rhs.split(",")])
    except NumberSyntaxError:
        raise OfrfError(bad) from None
    if ":" in rhs:
        if count < 1:
            raise OfrfError(f"grid '{spec}': count must be ≥ 1")
        if count > max_count:  # (before the axis is built)
            raise OfrfError(f"grid '{spec}': {count} values exceeds max_points={max_count}; raise max_points "
                            "(--max-points) to allow it")
        values = np.linspace(start, stop, count)
    if not np.all(np.isfinite(values)):
        raise OfrfError(f"grid '{spec}': values must be finite")
    return name, values


def _bytes_per_point(n_dofs: int, n_outputs: int, harmonics: int = 16) -> int:
    """Memory of one point of a sweep: its complex harmonics (outputs and dofs, stored about three times on
    the way: solver, chunk, dataset) and its status, message and diagnostics."""
    return 3 * 16 * (harmonics + 1) * (n_dofs + n_outputs) + 400


#: a chunk holds whole rows of the grid and about this many points at most (and at least ``CHUNK_MIN``):
#: enough chunks for a progress bar and for the workers of a cluster, each large enough that the threads
#: pay (``ofrf._threads.SERIAL_BELOW``) and the per-call overhead stays below a few per cent
CHUNK_MAX = 4096
CHUNK_MIN = 1024
#: chunks aimed at for a large grid
CHUNK_COUNT = 16


def chunk_bounds(shape: Sequence[int], chunk_size: int | None = None) -> list[tuple[int, int]]:
    """The chunks of a grid of ``shape``: flat index ranges ``[lo, hi)`` of whole rows (the last axis).

    A chunk is one batch call of the solver, and harmonic balance follows each row by natural continuation,
    so a row is never split: the result depends on the grid and ``chunk_size`` alone, not on where the
    chunks run.

    Parameters
    ----------
    shape
        The grid's shape (last axis fastest).
    chunk_size
        Points per chunk aimed at (rounded down to whole rows, at least one row); default from the grid's
        size: ``total / CHUNK_COUNT`` within ``[CHUNK_MIN, CHUNK_MAX]``.

    Examples
    --------
    >>> chunk_bounds((3, 4), chunk_size=9)
    [(0, 8), (8, 12)]
    >>> chunk_bounds((2, 5000))
    [(0, 5000), (5000, 10000)]
    """
    total = math.prod(shape)
    last = int(shape[-1])
    if chunk_size is None:
        chunk_size = min(CHUNK_MAX, max(CHUNK_MIN, -(-total // CHUNK_COUNT)))
    step = max(1, int(chunk_size) // last) * last
    return [(lo, min(total, lo + step)) for lo in range(0, total, step)]


def sweep(
    system: PolynomialSystem,
    excitation: Excitation,
    grid: Mapping[str, Any],
    *,
    method: Method = "hb",
    chunk_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    outputs: Sequence[str] | None = None,
    max_points: int | None = None,
    max_memory: int | str | None = None,
    threads: int | None = None,
    compute: Compute | None = None,
    store: str | Path | None = None,
    **options: Any,
) -> Any:
    """Steady states over the outer product of grid axes.

    Parameters
    ----------
    system
        The model.
    excitation
        The excitation; grid axes named after its sweepable fields
        (``amplitude``, ``frequency``, ``phase``) vary it.
    grid
        Axis name → 1-D values; names are model parameters or excitation
        fields. The dataset's dimensions follow this order.
    method
        ``"hb"`` or ``"time"`` or a strategy object (see :func:`steady_state`).
    chunk_size
        Points per batch call aimed at (whole rows of the last axis; see :func:`chunk_bounds`). It bounds
        memory, sets the progress steps and the tasks of a cluster.
    progress
        Called as ``progress(done, total)`` after each chunk.
    outputs
        Names of the outputs stored (default: every output of the model; see
        :func:`~ofrf.solve.steady_state`).
    max_points, max_memory
        Cost guard (defaults :data:`ofrf._limits.MAX_POINTS`, ``MAX_MEMORY``):
        a grid with more points, or whose results would need more memory, is
        refused before anything is computed.
    threads
        threads of the compiled kernels per chunk (default: chosen by the chunk's size and the cores free right now; see
        :func:`ofrf._threads.choose_threads`).
    compute
        Where the chunks run (:class:`ofrf.compute.Compute`; default the cluster open around the call, see
        :func:`ofrf.compute.current_client`, else this process). The result is the same.
    store
        A folder (Zarr) to which each chunk's result is written as it comes: a sweep that was interrupted
        (Ctrl-C, a lost machine) resumes from the chunks written there when it is run again with the same
        arguments (see :mod:`ofrf.solve.sweep_store`).
    **options
        Method options.

    Notes
    -----
    Harmonic balance follows each row of the grid (the last axis) by natural
    continuation: a point starts from its neighbour's solution, or from the
    linear solution when that fails. Where several periodic solutions
    coexist, the one found therefore depends on the sweep direction, as in a
    measured frequency sweep.

    Returns
    -------
    xarray.Dataset
        Dimensions: the grid axes, then ``harmonic`` (and ``dof``). Variables:
        one complex variable per output (harmonics k = 0…H), ``dof_harmonics``,
        ``status`` and ``message`` (strings, one per point), ``harmonics_used``,
        ``residual``, ``iterations`` and, for HB with stability,
        ``max_floquet_multiplier``. A point that fails keeps its status and
        message; it never aborts the sweep. ``attrs["resumed_chunks"]`` counts
        the chunks read back from ``store``.
    """
    import xarray as xr

    from .. import __version__

    strategy = make_method(method, options)
    axes = _grid_axes(grid)
    n_out = len(system.output_names) if outputs is None else len(list(outputs))
    check_cost("sweep", math.prod(a.size for a in axes.values()), _bytes_per_point(system.n_dofs, n_out),
               max_points=max_points, max_memory=max_memory)
    exc_fields = set(excitation.sweepable)
    system.check_parameter_names([n for n in axes if n not in exc_fields])
    if chunk_size is not None and int(chunk_size) < 1:
        raise SolverOptionError("chunk_size must be ≥ 1")
    if outputs is not None:
        for o in outputs:
            system.output(o)
    bounds = chunk_bounds([a.size for a in axes.values()], chunk_size)
    tasks = _chunk_tasks(system, excitation, axes, bounds, strategy=strategy, outputs=outputs, threads=threads)
    chunks: list[Any] = [None] * len(bounds)
    total = bounds[-1][1]
    resumed = 0
    with contextlib.ExitStack() as stack:
        kept = None
        if store is not None:
            from .sweep_store import SweepStore

            kept = stack.enter_context(SweepStore.open(store, _fingerprint(system, excitation, axes, bounds,
                                                                           strategy, outputs)))
            for i in kept.done(len(bounds)):
                chunks[i] = kept.read(i)
            resumed = sum(c is not None for c in chunks)
        todo = [i for i, c in enumerate(chunks) if c is None]
        done = sum(hi - lo for (lo, hi), c in zip(bounds, chunks) if c is not None)
        if progress is not None and done:
            progress(done, total)

        def finished(j: int, data: Any) -> None:
            nonlocal done
            i = todo[j]
            if kept is not None:
                kept.write(i, data)
            chunks[i] = data
            done += bounds[i][1] - bounds[i][0]
            if progress is not None:
                progress(done, total)

        # (no cluster named: the one open around the call, e.g. the cluster of a study whose step this is)
        client = stack.enter_context(cluster(compute)) or current_client()
        run_tasks(_solve_chunk, [tasks[i] for i in todo], client=client, on_result=finished)
    data, coords = _variables(system, axes, chunks)
    attrs = {
        "model": system.name,
        "method": strategy.name,
        "excitation": json.dumps(excitation_fields(excitation), default=str),
        "parameters": json.dumps(system.parameter_values),
        "ofrf_version": __version__,
        "resumed_chunks": resumed,
    }
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    for n in axes:
        if n in exc_fields:
            ds[n].attrs["unit"] = {"amplitude": "input unit", "frequency": "rad/s", "phase": "rad"}[n]
        else:
            ds[n].attrs["unit"] = system.parameter(n).unit
    return ds


def _grid_axes(grid: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The grid's axes as flat float arrays, in the grid's order.

    Raises
    ------
    SolverOptionError
        No axis, or an empty one.
    """
    if not grid:
        raise SolverOptionError("grid: at least one axis is needed")
    axes = {}
    for name in grid:
        a = np.asarray(grid[name], dtype=float).reshape(-1)
        if a.size == 0:
            raise SolverOptionError(f"grid axis '{name}' is empty")
        axes[name] = a
    return axes


def _fingerprint(system: PolynomialSystem, excitation: Excitation, axes: Mapping[str, np.ndarray],
                 bounds: Sequence[tuple[int, int]], strategy: SteadyStateMethod,
                 outputs: Sequence[str] | None) -> str:
    """SHA-256 of everything a sweep's chunks depend on (what a store must match to be resumed from)."""
    from .. import __version__
    from ..files import model_to_dict

    payload = {"ofrf": __version__, "numpy": np.__version__, "model": model_to_dict(system),
               "excitation": excitation_fields(excitation), "method": repr(strategy),
               "outputs": None if outputs is None else list(outputs),
               "axes": {k: [float(x).hex() for x in v] for k, v in axes.items()}, "bounds": list(bounds)}
    text = json.dumps(payload, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _chunk_tasks(system: PolynomialSystem, excitation: Excitation, axes: Mapping[str, np.ndarray],
                 bounds: Sequence[tuple[int, int]], *, strategy: SteadyStateMethod, outputs: Sequence[str] | None,
                 threads: int | None) -> list[tuple[Any, ...]]:
    """The argument tuples of :func:`_solve_chunk`, one per chunk (last grid axis fastest).

    Each point chains to its neighbour along the last axis (natural continuation for harmonic balance).
    """
    names = list(axes)
    exc_fields = set(excitation.sweepable)
    param_axes = [n for n in names if n not in exc_fields]
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    flat = {n: m.reshape(-1) for n, m in zip(names, mesh)}
    last = axes[names[-1]].size
    tasks = []
    for lo, hi in bounds:
        values = {n: flat[n][lo:hi] for n in param_axes}
        exc = excitation.with_fields(**{n: flat[n][lo:hi] for n in names if n in exc_fields}) \
            if any(n in exc_fields for n in names) else excitation
        chain = (np.arange(lo, hi) % last) != 0
        chain[0] = False
        tasks.append((system, exc, strategy, values or None, chain, outputs, threads, hi - lo))
    return tasks


def _solve_chunk(system: PolynomialSystem, excitation: Excitation, strategy: SteadyStateMethod,
                 values: dict[str, np.ndarray] | None, chain: np.ndarray, outputs: Sequence[str] | None,
                 threads: int | None, size: int) -> dict[str, Any]:
    """One chunk's steady states as flat arrays (see :func:`chunk_arrays`); runs here or on a worker."""
    with kernel_tier("compiled"):  # (a chunk's numbers must not depend on the process that ran it)
        res = steady_state(system, excitation, method=strategy, values=values, chain=chain, outputs=outputs,
                           threads=threads)
    if res.size != size:  # excitation-only grid of size 1 etc.
        raise SolverOptionError("internal: batch size mismatch")  # pragma: no cover
    return chunk_arrays(res)


def chunk_arrays(res: Any) -> dict[str, Any]:
    """A :class:`~ofrf.solve.result.SteadyState` as the flat arrays of a sweep chunk.

    Parameters
    ----------
    res
        The chunk's steady states (``B`` points).

    Returns
    -------
    dict
        ``outputs`` (names), ``output_harmonics`` ``(B, n_out, H+1)``, ``dof_harmonics`` ``(B, n, H+1)``,
        ``status``, ``message`` (str), ``harmonics_used``, ``residual``, ``iterations`` and
        ``max_floquet_multiplier`` (``None`` without stability).
    """
    names = list(res.output_names)
    Q = np.asarray(res.dof_harmonics)
    Y = np.stack([np.asarray(res.output_harmonics[n]) for n in names], axis=1) if names else \
        np.zeros((Q.shape[0], 0, Q.shape[-1]), dtype=complex)
    mu = None if res.floquet_multipliers is None else np.max(np.abs(res.floquet_multipliers), axis=1)
    return {"outputs": names, "output_harmonics": Y, "dof_harmonics": Q,
            "status": np.array([s.value for s in res.status], dtype=str),
            "message": np.array(res.message, dtype=str), "harmonics_used": np.asarray(res.harmonics_used),
            "residual": np.asarray(res.residual), "iterations": np.asarray(res.iterations),
            "max_floquet_multiplier": mu}


def _variables(system: PolynomialSystem, axes: Mapping[str, np.ndarray],
               chunks: Sequence[dict[str, Any]]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The dataset's variables and coordinates from the chunks' arrays (harmonics padded to the largest H)."""
    shape = tuple(a.size for a in axes.values())
    H = max(c["dof_harmonics"].shape[-1] for c in chunks) - 1

    def padded(arr: np.ndarray) -> np.ndarray:
        if arr.shape[-1] == H + 1:
            return arr
        out = np.zeros(arr.shape[:-1] + (H + 1,), dtype=complex)
        out[..., : arr.shape[-1]] = arr
        return out

    def cat(key: str, f: Callable[[np.ndarray], np.ndarray] = np.asarray) -> np.ndarray:
        return np.concatenate([f(c[key]) for c in chunks], axis=0)

    dims = tuple(axes)
    coords: dict[str, Any] = dict(axes)
    coords["harmonic"] = np.arange(H + 1)
    coords["dof"] = list(system.dofs)
    data: dict[str, Any] = {}
    Y = cat("output_harmonics", padded)
    for k, name in enumerate(chunks[0]["outputs"]):
        o = system.output(name)
        data[o.name] = (dims + ("harmonic",), Y[:, k].reshape(shape + (H + 1,)),
                        {"unit": o.unit, "description": o.description or o.name,
                         "convention": "complex two-sided coefficient Y_k; amplitude 2|Y_k|"})
    Q = cat("dof_harmonics", padded)
    data["dof_harmonics"] = (dims + ("dof", "harmonic"), Q.reshape(shape + Q.shape[1:]))
    for key in ("status", "message"):
        data[key] = (dims, cat(key, lambda a: np.asarray(a, dtype=str)).reshape(shape))
    for key in ("harmonics_used", "residual", "iterations"):
        data[key] = (dims, cat(key).reshape(shape))
    if all(c["max_floquet_multiplier"] is not None for c in chunks):
        data["max_floquet_multiplier"] = (dims, cat("max_floquet_multiplier").reshape(shape))
    return data, coords


def write_netcdf(ds: Any, path: str | Path) -> Path:
    """Write a sweep dataset as NetCDF (complex variables stored as ``<name>_real``/``<name>_imag``).

    The file is written to a temporary name and renamed, so an interrupted
    write never leaves a truncated file under ``path``.

    Parameters
    ----------
    ds
        Dataset returned by :func:`sweep` (an :class:`xarray.Dataset`).
    path
        Output NetCDF file.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    p = Path(path)
    out = ds.copy()
    for name in list(out.data_vars):
        v = out[name]
        if np.iscomplexobj(v.values):
            out[f"{name}_real"] = v.real.assign_attrs(v.attrs, complex_part="real", complex_of=name)
            out[f"{name}_imag"] = v.imag.assign_attrs(v.attrs, complex_part="imag", complex_of=name)
            out = out.drop_vars(name)
    tmp = p.with_name(p.name + ".tmp")
    out.to_netcdf(tmp, engine="scipy")
    tmp.replace(p)
    return p


def read_netcdf(path: str | Path) -> Any:
    """Read a file written by :func:`write_netcdf`, restoring complex variables.

    Parameters
    ----------
    path
        NetCDF file written by :func:`write_netcdf`.

    Returns
    -------
    xarray.Dataset
        The sweep dataset, loaded into memory.
    """
    import xarray as xr

    ds = xr.open_dataset(path, engine="scipy").load()
    for name in list(ds.data_vars):
        if name in ds and ds[name].attrs.get("complex_part") == "real":
            base = ds[name].attrs["complex_of"]
            attrs = {k: v for k, v in ds[name].attrs.items() if k not in ("complex_part", "complex_of")}
            ds[base] = (ds[name] + 1j * ds[f"{base}_imag"]).assign_attrs(attrs)
            ds = ds.drop_vars([name, f"{base}_imag"])
    return ds
