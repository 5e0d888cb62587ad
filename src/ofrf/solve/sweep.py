"""Batched sweeps over parameters, amplitudes and frequencies → :class:`xarray.Dataset`."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._input import NumberSyntaxError, number_or_reason
from .._limits import MAX_POINTS, check_cost
from ..errors import OfrfError, SolverOptionError
from ..excitation.signals import Excitation, excitation_fields
from ..model.system import PolynomialSystem
from .api import Method, make_method, steady_state
from .method import SteadyStateMethod

__all__ = ["sweep", "grid_axis", "write_netcdf", "read_netcdf"]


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


def sweep(
    system: PolynomialSystem,
    excitation: Excitation,
    grid: Mapping[str, Any],
    *,
    method: Method = "hb",
    chunk_size: int = 4096,
    progress: Callable[[int, int], None] | None = None,
    outputs: Sequence[str] | None = None,
    max_points: int | None = None,
    max_memory: int | str | None = None,
    threads: int | None = None,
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
        Points solved per batch call (bounds memory; progress is reported per chunk).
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
        numba threads per chunk (default: chosen by the chunk's size and the cores free right now; see
        :func:`ofrf._threads.choose_threads`).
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
        message; it never aborts the sweep.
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
    if int(chunk_size) < 1:
        raise SolverOptionError("chunk_size must be ≥ 1")
    chunks = _solve_chunks(system, excitation, axes, strategy=strategy, chunk_size=int(chunk_size),
                           progress=progress, outputs=outputs, threads=threads)
    data, coords = _variables(system, axes, chunks)
    attrs = {
        "model": system.name,
        "method": strategy.name,
        "excitation": json.dumps(excitation_fields(excitation), default=str),
        "parameters": json.dumps(system.parameter_values),
        "ofrf_version": __version__,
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


def _solve_chunks(system: PolynomialSystem, excitation: Excitation, axes: Mapping[str, np.ndarray], *,
                  strategy: SteadyStateMethod, chunk_size: int, progress: Callable[[int, int], None] | None,
                  outputs: Sequence[str] | None, threads: int | None = None) -> list[Any]:
    """The steady states of the grid's outer product (last axis fastest), ``chunk_size`` points per call.

    Each point chains to its neighbour along the last axis (natural continuation for harmonic balance).
    Returns one :class:`~ofrf.solve.result.SteadyState` per chunk, in order.
    """
    names = list(axes)
    exc_fields = set(excitation.sweepable)
    param_axes = [n for n in names if n not in exc_fields]
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    flat = {n: m.reshape(-1) for n, m in zip(names, mesh)}
    total = flat[names[0]].size
    last = axes[names[-1]].size
    chunks = []
    for lo in range(0, total, chunk_size):
        sl = slice(lo, min(total, lo + chunk_size))
        values = {n: flat[n][sl] for n in param_axes}
        exc = excitation.with_fields(**{n: flat[n][sl] for n in names if n in exc_fields}) \
            if any(n in exc_fields for n in names) else excitation
        if not values and exc is excitation:
            values = None
        # natural continuation along the last grid axis: each point starts from its neighbour
        chain = (np.arange(sl.start, sl.stop) % last) != 0
        chain[0] = False
        res = steady_state(system, exc, method=strategy, values=values, chain=chain, outputs=outputs,
                           threads=threads)
        if res.size != sl.stop - sl.start:  # excitation-only grid of size 1 etc.
            raise SolverOptionError("internal: batch size mismatch")  # pragma: no cover
        chunks.append(res)
        if progress is not None:
            progress(sl.stop, total)
    return chunks


def _variables(system: PolynomialSystem, axes: Mapping[str, np.ndarray],
               chunks: Sequence[Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The dataset's variables and coordinates from the chunks' results (harmonics padded to the largest H)."""
    shape = tuple(a.size for a in axes.values())
    H = max(r.dof_harmonics.shape[-1] for r in chunks) - 1

    def padded(arr: np.ndarray) -> np.ndarray:
        if arr.shape[-1] == H + 1:
            return arr
        out = np.zeros(arr.shape[:-1] + (H + 1,), dtype=complex)
        out[..., : arr.shape[-1]] = arr
        return out

    def cat(f: Callable[[Any], np.ndarray]) -> np.ndarray:
        if len(chunks) == 1:
            return np.asarray(f(chunks[0]))
        return np.concatenate([f(r) for r in chunks], axis=0)

    dims = tuple(axes)
    coords: dict[str, Any] = dict(axes)
    coords["harmonic"] = np.arange(H + 1)
    coords["dof"] = list(system.dofs)
    data: dict[str, Any] = {}
    for name in chunks[0].output_names:
        o = system.output(name)
        Y = cat(lambda r, o=o: padded(r.output_harmonics[o.name]))
        data[o.name] = (dims + ("harmonic",), Y.reshape(shape + (H + 1,)),
                        {"unit": o.unit, "description": o.description or o.name,
                         "convention": "complex two-sided coefficient Y_k; amplitude 2|Y_k|"})
    Q = cat(lambda r: padded(r.dof_harmonics))
    data["dof_harmonics"] = (dims + ("dof", "harmonic"), Q.reshape(shape + Q.shape[1:]))
    data["status"] = (dims, cat(lambda r: np.array([s.value for s in r.status], dtype=str)).reshape(shape))
    data["message"] = (dims, cat(lambda r: np.array(r.message, dtype=str)).reshape(shape))
    data["harmonics_used"] = (dims, cat(lambda r: r.harmonics_used).reshape(shape))
    data["residual"] = (dims, cat(lambda r: r.residual).reshape(shape))
    data["iterations"] = (dims, cat(lambda r: r.iterations).reshape(shape))
    if all(r.floquet_multipliers is not None for r in chunks):
        mu = cat(lambda r: np.max(np.abs(r.floquet_multipliers), axis=1))
        data["max_floquet_multiplier"] = (dims, mu.reshape(shape))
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
