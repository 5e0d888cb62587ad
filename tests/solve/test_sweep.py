"""Batched sweeps: datasets, statuses per point, NetCDF."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.errors import ExcitationError, ModelError, OfrfError, SolverOptionError
from ofrf.excitation import BaseSine
from ofrf.solve import steady_state
from ofrf.solve.sweep import grid_axis, read_netcdf, sweep, write_netcdf

from ..conftest import rel_err


def test_parameter_grid_matches_pointwise(m2):
    a = np.array([0.0, 2000.0, 4000.0])
    b = np.array([0.0, 2000.0])
    calls = []
    ds = sweep(m2, BaseSine(0.05, 7.6), {"a": a, "b": b}, chunk_size=4, progress=lambda d, t: calls.append((d, t)))
    assert ds["transmitted_force"].dims == ("a", "b", "harmonic")
    assert ds["status"].shape == (3, 2)
    assert calls == [(4, 6), (6, 6)]
    for i, av in enumerate(a):
        for j, bv in enumerate(b):
            r = steady_state(m2.with_values(a=av, b=bv), BaseSine(0.05, 7.6))
            assert str(ds["status"].values[i, j]) == r.status[0].value
            Y = ds["transmitted_force"].values[i, j, : r.harmonics().shape[1]]
            # the sweep starts each point from its neighbour: same solution within the Newton tolerance
            assert rel_err(Y, r.harmonics("transmitted_force")[0]) < 1e-9
    # (4000, 0) is the non-dissipative damper: its status says so, its neighbours are fine
    assert ds["status"].sel(a=4000.0, b=0.0).item() == "unstable"
    assert ds["status"].sel(a=2000.0, b=2000.0).item() == "converged"


def test_failed_points_do_not_poison_the_batch(m2):
    # one Newton iteration, no continuation: strongly nonlinear points fail, the linear one converges
    ds = sweep(m2, BaseSine(0.05, 7.6), {"a": [0.0, 5000.0]}, max_iter=1, continuation="none")
    st = ds["status"].values
    assert st[0] == "converged"
    assert st[1] == "failed"
    assert "Newton did not converge" in str(ds["message"].values[1])
    # the converged point keeps its numbers; the failed one holds NaN, never its last Newton iterate
    assert np.all(np.isfinite(ds["transmitted_force"].values[0]))
    assert np.all(np.isnan(ds["transmitted_force"].values[1]))
    assert np.all(np.isnan(ds["dof_harmonics"].values[1]))


def test_excitation_axes(m2):
    ds = sweep(m2.with_values(a=1882.0, b=1641.0), BaseSine(0.05, 7.6),
               {"amplitude": [0.01, 0.05, 0.1], "frequency": [4.0, 7.6, 10.0]})
    assert ds["transmitted_force"].dims == ("amplitude", "frequency", "harmonic")
    r = steady_state(m2.with_values(a=1882.0, b=1641.0), BaseSine(0.1, 4.0))
    got = 2 * abs(ds["transmitted_force"].sel(amplitude=0.1, frequency=4.0, harmonic=1).item())
    assert got == pytest.approx(r.amplitude("transmitted_force")[0], rel=1e-10)
    ds_t = sweep(m2.with_values(a=1882.0, b=1641.0), BaseSine(0.05, 7.6), {"frequency": [6.0, 7.6]}, method="time")
    assert list(ds_t["status"].values) == ["converged", "converged"]
    assert "max_floquet_multiplier" not in ds_t


def test_netcdf_round_trip(tmp_path, m2):
    ds = sweep(m2, BaseSine(0.05, 7.6), {"a": [0.0, 1882.0], "b": [1641.0]})
    path = write_netcdf(ds, tmp_path / "s.nc")
    back = read_netcdf(path)
    np.testing.assert_array_equal(back["transmitted_force"].values, ds["transmitted_force"].values)
    assert list(back["status"].values.ravel()) == list(ds["status"].values.ravel())
    assert back["transmitted_force"].attrs["unit"] == "N"
    assert not (tmp_path / "s.nc.tmp").exists()


def test_sweep_errors(m2):
    with pytest.raises(ModelError, match="unknown parameter 'q'"):
        sweep(m2, BaseSine(0.05, 7.6), {"q": [1.0]})
    with pytest.raises(SolverOptionError, match="at least one axis"):
        sweep(m2, BaseSine(0.05, 7.6), {})
    with pytest.raises(SolverOptionError, match="unknown option 'harmonicz'"):
        sweep(m2, BaseSine(0.05, 7.6), {"a": [1.0]}, harmonicz=3)
    with pytest.raises(ExcitationError, match="frequency must be positive"):
        sweep(m2, BaseSine(0.05, 7.6), {"frequency": [0.0, 1.0]})


@pytest.mark.parametrize(
    "spec, name, values",
    [("a=0:10:3", "a", [0, 5, 10]), ("b=1,2.5", "b", [1, 2.5]), (" c = -1:1:2", "c", [-1, 1])],
)
def test_grid_axis(spec, name, values):
    n, v = grid_axis(spec)
    assert n == name
    np.testing.assert_allclose(v, values)


@pytest.mark.parametrize("spec", ["a", "a=0:1", "a=x:1:3", "a=0:1:0", "a=1,,2", "a=0:1:2:3"])
def test_grid_axis_errors(spec):
    with pytest.raises(OfrfError):
        grid_axis(spec)


def test_sweep_of_selected_outputs(m2):
    grid = {"a": [0.0, 1882.0], "b": [1641.0, 3000.0]}
    full = sweep(m2, BaseSine(0.05, 7.6), grid)
    part = sweep(m2, BaseSine(0.05, 7.6), grid, outputs=["transmitted_force"])
    assert "transmitted_force" in part and "body_acceleration" not in part and "body_acceleration" in full
    np.testing.assert_array_equal(part["transmitted_force"].values, full["transmitted_force"].values)
    with pytest.raises(ModelError, match="unknown output 'force'"):
        sweep(m2, BaseSine(0.05, 7.6), grid, outputs=["force"])
