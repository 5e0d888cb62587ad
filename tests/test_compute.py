"""Where the work runs (ofrf.compute): sweeps and studies on a dask.distributed cluster give the local result,
a lost worker's chunks are recomputed, an interrupted sweep resumes from its store, and bad cluster options
get one-line errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ofrf.compute import Compute, ComputeError, cluster, run_tasks
from ofrf.errors import OfrfError
from ofrf.files import load_model
from ofrf.solve.sweep import chunk_bounds, read_netcdf, sweep

ROOT = Path(__file__).resolve().parents[1]
M2 = ROOT / "examples" / "m2_quarter_car.toml"
#: 20 × 500 = 10⁴ points of the M2 quarter car: damper coefficient a by frequency (rad/s)
GRID = {"a": np.linspace(0.0, 4000.0, 20), "frequency": np.linspace(2.0, 20.0, 500)}


def run_cli(*args: str) -> tuple[int, str, str]:
    """``ofrf ARGS`` in a fresh process: ``(exit code, stdout, stderr)``."""
    p = subprocess.run([sys.executable, "-m", "ofrf", *args], capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def _m2():
    return load_model(M2)


def _same(a, b) -> None:
    """Equal datasets: every variable and coordinate bit for bit (the attributes aside)."""
    assert a.drop_attrs().identical(b.drop_attrs())


@pytest.fixture(scope="module")
def local_result():
    system, exc = _m2()
    return sweep(system, exc, GRID, )


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed")
    import logging

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=logging.CRITICAL) as lc, distributed.Client(lc) as client:
        yield lc, client


# -- the options --------------------------------------------------------------------------------------------

@pytest.mark.parametrize(("kwargs", "message"), [
    ({"workers": 0}, "--workers must be ≥ 1, got 0"),
    ({"workers": -3}, "--workers must be ≥ 1, got -3"),
    ({"workers": True}, "--workers must be an integer"),
    ({"workers": 100000}, "at most 256 local worker processes"),
    ({"scheduler": "localhost"}, "expected an address such as tcp://host:8786"),
    ({"scheduler": "tcp://h:1", "workers": 2}, "not both"),
])
def test_bad_compute_options_are_refused(kwargs, message):
    with pytest.raises(ComputeError, match=message):
        Compute(**kwargs)


def test_local_tasks_run_in_order_and_errors_propagate():
    got = []
    with cluster(Compute()) as client:
        assert client is None
        run_tasks(divmod, [(7, 2), (9, 4)], client=client, on_result=lambda i, r: got.append((i, r)))
    assert got == [(0, (3, 1)), (1, (2, 1))]
    with pytest.raises(ZeroDivisionError):
        run_tasks(divmod, [(1, 0)], client=None, on_result=lambda i, r: None)
    # a result may bring further tasks (steps whose inputs it computed): they run with the next indices
    chain: list[tuple[int, int]] = []

    def follow(i: int, r: int) -> list[tuple[int, int]]:
        chain.append((i, r))
        return [(r + 1, 0)] if r < 3 else []

    run_tasks(max, [(0, 1)], client=None, on_result=follow)
    assert chain == [(0, 1), (1, 2), (2, 3)]


def test_chunks_are_whole_rows_that_cover_the_grid():
    for shape, size in [((20, 500), None), ((20, 500), 1200), ((3, 7, 11), 50), ((1,), None), ((4, 5000), 10)]:
        bounds = chunk_bounds(shape, size)
        last = shape[-1]
        assert bounds[0][0] == 0 and bounds[-1][1] == int(np.prod(shape))
        assert all(b[1] == c[0] for b, c in zip(bounds, bounds[1:]))
        assert all(lo % last == 0 for lo, _ in bounds)  # a row is never split
    assert chunk_bounds((20, 500)) == [(i, i + 1000) for i in range(0, 10000, 1000)]  # the default: 1024 → 2 rows


def test_local_runs_need_no_dask_and_cluster_runs_say_what_to_install(tmp_path):
    """With dask, distributed and zarr not importable, a sweep and a study run here; the cluster and the store
    name the extra to install."""
    code = f"""
import sys
for m in ("dask", "distributed", "zarr"):
    sys.modules[m] = None  # (import raises ImportError)
import numpy as np
from ofrf.compute import Compute
from ofrf.errors import OfrfError
from ofrf.files import load_model
from ofrf.solve.sweep import sweep
from ofrf.studies.runner import run_study
s, e = load_model({str(M2)!r})
print(sweep(s, e, {{"frequency": np.linspace(2, 20, 50)}}).status.size)
print(run_study({str(ROOT / "examples" / "study_sweep.toml")!r}, {str(tmp_path / "o")!r}, report=False).status.value)
for kw in ({{"compute": Compute(workers=2)}}, {{"store": {str(tmp_path / "s")!r}}}):
    try:
        sweep(s, e, {{"frequency": np.linspace(2, 20, 5)}}, **kw)
    except OfrfError as exc:
        print(exc)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [
        "50", "unstable", "running on a cluster needs dask.distributed: pip install 'ofrf[distributed]'",
        "--store needs zarr: pip install 'ofrf[distributed]'"]


# -- the store ----------------------------------------------------------------------------------------------

def test_a_stored_sweep_reads_back_identically_and_resumes(tmp_path, local_result):
    system, exc = _m2()
    store = tmp_path / "s.zarr"
    first = sweep(system, exc, GRID, store=store)
    _same(first, local_result)
    assert first.attrs["resumed_chunks"] == 0
    assert len(list(store.glob("chunk-*"))) == 10  # (the default chunks: two rows of 500)
    # two chunks lost (a run killed before writing them): only those are computed again
    for name in ("chunk-000003", "chunk-000007"):
        import shutil

        shutil.rmtree(store / name)
    again = sweep(system, exc, GRID, store=store)
    assert again.attrs["resumed_chunks"] == 8
    _same(again, local_result)


def test_a_store_of_another_sweep_or_folder_is_refused(tmp_path):
    system, exc = _m2()
    store = tmp_path / "s.zarr"
    sweep(system, exc, {"frequency": np.linspace(2, 20, 30)}, store=store)
    with pytest.raises(OfrfError, match="holds the chunks of another sweep"):
        sweep(system, exc, {"frequency": np.linspace(2, 20, 31)}, store=store)
    with pytest.raises(OfrfError, match="holds the chunks of another sweep"):
        sweep(system.with_values(a=100.0), exc, {"frequency": np.linspace(2, 20, 30)}, store=store)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(OfrfError, match="not empty and not a sweep store"):
        sweep(system, exc, {"frequency": np.linspace(2, 20, 30)}, store=other)
    assert (other / "notes.txt").read_text() == "mine"
    (store / ".lock").write_text(str(os.getppid()))  # a live process holds it
    with pytest.raises(OfrfError, match="in use by another sweep"):
        sweep(system, exc, {"frequency": np.linspace(2, 20, 30)}, store=store)
    (store / ".lock").write_text("999999999")  # a process that is gone: taken over
    assert sweep(system, exc, {"frequency": np.linspace(2, 20, 30)}, store=store).attrs["resumed_chunks"] == 1


def test_sigint_interrupted_sweep_resumes_from_its_chunks(tmp_path, local_result):
    """The command line, killed by SIGINT after some chunks: exit 130, chunks kept; the re-run computes the rest."""
    store, out = tmp_path / "s.zarr", tmp_path / "a.nc"
    args = [str(M2), "--grid", "a=0:4000:20", "--grid", "frequency=2:20:500", "--store", str(store),
            "--out", str(out), "--json"]
    # (one thread, the same numbers: the chunks take longer, so that the interruption lands before the last one)
    # (SIGINT restored to its default in the child: a suite started in the background by a shell runs with
    # SIGINT ignored, which the child inherits, and then the sweep ran to its end)
    proc = subprocess.Popen([sys.executable, "-m", "ofrf", "sweep", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "OFRF_THREADS": "1"},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.monotonic()
    while not any(store.glob("chunk-*")) and time.monotonic() - t0 < 120 and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    stdout, err = proc.communicate(timeout=60)
    written = len(list(store.glob("chunk-*")))
    assert proc.returncode == 130, (proc.returncode, written, err, stdout[-300:])
    assert "run the same command again to resume" in err
    assert 1 <= written < 10
    assert not out.exists()
    rc, text, _ = run_cli("sweep", *args)
    assert rc == 1  # (some orbits are unstable)
    _same(read_netcdf(out), local_result)
    assert len(list(store.glob("chunk-*"))) == 10
    assert json.loads(text)["resumed_chunks"] == written


# -- on a cluster -------------------------------------------------------------------------------------------

def test_a_local_cluster_sweep_equals_the_local_run(local_result):
    pytest.importorskip("distributed")
    system, exc = _m2()
    seen = []
    ds = sweep(system, exc, GRID, compute=Compute(workers=2),
               progress=lambda done, total: seen.append(done))
    _same(ds, local_result)
    assert sorted(seen) == seen and seen[-1] == 10000 and len(seen) == 10


def test_a_worker_killed_mid_sweep_still_gives_the_full_equal_result(dask_cluster, local_result):
    lc, client = dask_cluster
    system, exc = _m2()
    pids = client.run(os.getpid)  # worker address → PID
    killed = []

    def kill_a_busy_worker(done: int, total: int) -> None:
        if killed:
            return
        busy = [w for w, keys in client.processing().items() if keys and w in pids]
        if busy:
            os.kill(pids[busy[0]], signal.SIGKILL)
            killed.append((busy[0], pids[busy[0]], tuple(client.processing()[busy[0]])))

    ds = sweep(system, exc, GRID, compute=Compute(scheduler=lc.scheduler_address),
               progress=kill_a_busy_worker)
    assert killed and killed[0][2], "no worker was busy when the first chunk came back"
    with pytest.raises(ProcessLookupError):
        os.kill(killed[0][1], 0)  # it is gone …
    _same(ds, local_result)  # … and its chunks were computed elsewhere


def test_a_study_on_a_cluster_equals_the_local_run(tmp_path, dask_cluster):
    from ofrf.studies.runner import run_study

    lc, _ = dask_cluster
    study = ROOT / "examples" / "study_design.toml"  # a design step and two steps that use its optimum
    here = run_study(study, tmp_path / "here", report=False)
    there = run_study(study, tmp_path / "there", report=False, compute=Compute(scheduler=lc.scheduler_address))
    assert [s.name for s in here.steps] == [s.name for s in there.steps] and len(here.steps) >= 3
    for a, b in zip(here.steps, there.steps):
        assert (a.key, a.status, a.files, a.summary) == (b.key, b.status, b.files, b.summary)
        assert not b.cached
    again = run_study(study, tmp_path / "there", report=False, compute=Compute(scheduler=lc.scheduler_address))
    assert all(s.cached for s in again.steps)


def test_a_study_file_compute_table_is_used_and_checked(tmp_path):
    pytest.importorskip("distributed")
    from ofrf.studies.runner import run_study

    text = (ROOT / "examples" / "study_sweep.toml").read_text()
    f = tmp_path / "s.toml"
    f.write_text(text.replace('"m2_quarter_car.toml"', repr(str(M2)).replace("'", '"')) + "\n[compute]\nworkers = 0\n")
    rc, _, err = run_cli("run", str(f), "--out", str(tmp_path / "o"))
    assert rc == 2 and "compute.workers" in err and len(err.strip().splitlines()) == 1
    f.write_text(f.read_text().replace("workers = 0", "scheduler = \"tcp://127.0.0.1:9\""))
    t0 = time.monotonic()
    with pytest.raises(ComputeError, match="tcp://127.0.0.1:9: no scheduler reachable"):
        run_study(f, tmp_path / "o", report=False)
    assert time.monotonic() - t0 < 10


def test_cluster_command_line_errors_are_one_line(tmp_path):
    t0 = time.monotonic()
    rc, _, err = run_cli("sweep", str(M2), "--grid", "frequency=2:20:10", "--out", str(tmp_path / "a.nc"),
                         "--scheduler", "tcp://127.0.0.1:9", "--json")
    took = time.monotonic() - t0
    assert rc == 2 and took < 10
    assert err.strip().splitlines() == [err.strip()] and "tcp://127.0.0.1:9: no scheduler reachable" in err
    for cmd in (["sweep", str(M2), "--grid", "frequency=2:20:10", "--out", str(tmp_path / "a.nc")],
                ["run", str(ROOT / "examples" / "study_sweep.toml"), "--out", str(tmp_path / "o")],
                ["design", str(ROOT / "examples" / "study_design.toml"), "--out", str(tmp_path / "d")],
                ["vehicle", "ride", str(ROOT / "examples" / "thesis_chapter4.toml"), "--out", str(tmp_path / "v")]):
        rc, _, err = run_cli(*cmd, "--workers", "0")
        assert rc == 2 and err.strip() == "error: --workers must be ≥ 1, got 0"


def test_continuation_batches_on_a_cluster_equal_the_local_run(dask_cluster):
    from ofrf import BaseSine, quarter_car_1dof
    from ofrf.solve.continuation import BRANCH_CHUNK, continue_branches

    lc, _ = dask_cluster
    car = quarter_car_1dof()
    values = {"a": np.linspace(0.0, 2000.0, 40), "b": np.linspace(0.0, 2000.0, 40)}
    args = (car, BaseSine(0.05, 4.0), "frequency", (4.0, 12.0))
    here = continue_branches(*args, values=values, chunk_size=BRANCH_CHUNK)
    one = continue_branches(*args, values=values)
    there = continue_branches(*args, values=values, compute=Compute(scheduler=lc.scheduler_address))
    assert len(here) == len(there) == len(one) == 40
    for a, b, c in zip(here, there, one):
        xa, xb, xc = a.to_xarray(), b.to_xarray(), c.to_xarray()
        assert xa.identical(xb)  # bit for bit, attributes included
        np.testing.assert_allclose(xa["dof_harmonics"].values, xc["dof_harmonics"].values, rtol=0, atol=1e-12)
    with pytest.raises(OfrfError, match="chunk_size must be ≥ 1"):
        continue_branches(*args, values=values, chunk_size=0)


def test_a_local_cluster_rides_a_batch_to_the_local_results(dask_cluster):
    """Rides in chunks on two workers (a scheduler address, as `--scheduler` gives): the same numbers as in
    this process, ride by ride (a ride's step does not depend on its batch)."""
    import numpy as np

    from ofrf.vehicle import RideCase, SpeedProfile, iso8608_road, quarter_car_2dof, simulate_rides
    from ofrf.vehicle.ride import CLUSTER_CHUNK

    lc, _ = dask_cluster
    car = quarter_car_2dof(damper="1000*v + 1641*v**3")
    road = iso8608_road("C", length=200.0, seed=1, components=80)
    cases = [RideCase(road, SpeedProfile(v, ramp=0.0), {"cs": c, "b": b}) for v in (8.0, 15.0)
             for c in (800.0, 2500.0, 6000.0) for b in (0.0, 3000.0, 6000.0)]
    assert len(cases) > CLUSTER_CHUNK  # (more than one task)
    here = simulate_rides(car, cases, duration=6.0, fs=200.0)
    there = simulate_rides(car, cases, duration=6.0, fs=200.0, compute=Compute(scheduler=lc.scheduler_address))
    for a, b in zip(here, there):
        assert np.array_equal(a.outputs["body_acceleration"], b.outputs["body_acceleration"])
        assert a.status == b.status and a.window == b.window


def test_a_pareto_design_on_a_cluster_equals_the_local_one(dask_cluster):
    """The sampled and verification rides of a Pareto design on two workers: the same front."""
    from ofrf.design import pareto
    from ofrf.vehicle import RideCase, SpeedProfile, iso8608_road, quarter_car_2dof

    lc, _ = dask_cluster
    car = quarter_car_2dof(damper="1000*v + 1641*v**3")
    road = iso8608_road("C", length=400.0, seed=1, period=40.0, n_band=(0.05, 2.83))
    cases = [RideCase(road, SpeedProfile(15.0, ramp=0.0))]
    kw = dict(samples=12, verify=3, check=0, population=20, generations=10)
    objectives = ["body_acceleration_Wk_rms", "dynamic_tyre_load_ratio_zr"]
    space = {"cs": (1500.0, 9000.0), "b": (0.0, 6000.0)}
    here = pareto(car, space, objectives, cases, **kw)
    there = pareto(car, space, objectives, cases, compute=Compute(scheduler=lc.scheduler_address), **kw)
    assert here.rows() == there.rows() and here.rows()


def _tasks_named(stream, name: str) -> int:
    """How many tasks of a ``get_task_stream`` record ran ``name`` (its key starts with the function's name)."""
    return sum(str(t["key"]).split("-")[0] == name for t in stream.data)


def test_a_chunked_batch_joins_its_chunks_in_order_and_equals_it_on_a_cluster(dask_cluster):
    """3000 chained points (60 bands of 50 frequencies) on the worst stable orbit: chunks of whole bands, joined
    in order; the same bit for bit on two workers; each chunk as its own call; the unsplit call (whose
    truncation order is chosen over all points) within harmonic balance's truncation target."""
    import distributed

    from ofrf import BaseSine, quarter_car_1dof
    from ofrf.solve import kernel_tier, steady_state, steady_state_chunked

    _, client = dask_cluster
    car = quarter_car_1dof()
    rows, nb = 60, 50
    values = {"b": np.repeat(np.linspace(0.0, 3000.0, rows), nb)}
    chain = np.ones(rows * nb, dtype=bool)
    chain[::nb] = False
    exc = BaseSine(0.05, np.tile(np.linspace(3.0, 15.0, nb), rows))
    kw = dict(values=values, chain=chain, response="worst-stable", outputs=["transmitted_force"])
    here = steady_state_chunked(car, exc, group=nb, **kw)
    bounds = chunk_bounds((rows, nb))
    assert len(bounds) == 3 and all(lo % nb == 0 for lo, _ in bounds)
    with distributed.get_task_stream(client) as stream:
        there = steady_state_chunked(car, exc, group=nb, client=client, **kw)
    assert _tasks_named(stream, "_solve_task") == len(bounds)
    assert here.to_xarray().identical(there.to_xarray())
    assert here.message == there.message and len(here.details["stable_orbits"]) == rows * nb
    lo, hi = bounds[1]
    part_chain = chain[lo:hi].copy()
    with kernel_tier("compiled"):
        part = steady_state(car, BaseSine(0.05, exc.frequency[lo:hi]), values={"b": values["b"][lo:hi]},
                            chain=part_chain, response="worst-stable", outputs=["transmitted_force"])
        whole = steady_state(car, exc, **kw)
    H = part.dof_harmonics.shape[-1]
    assert np.array_equal(here.dof_harmonics[lo:hi, :, :H], part.dof_harmonics, equal_nan=True)
    assert not np.any(here.dof_harmonics[lo:hi, :, H:])  # (padded with zeros above the chunk's order)
    assert list(here.status) == list(whole.status) and here.status[0].value == "converged"
    from ofrf.solve import HarmonicBalance

    h = min(H, whole.dof_harmonics.shape[-1])
    np.testing.assert_allclose(here.dof_harmonics[..., :h], whole.dof_harmonics[..., :h], rtol=0,
                               atol=HarmonicBalance().harmonic_tol * np.nanmax(np.abs(whole.dof_harmonics)))


def _text(design) -> str:
    """A design result as text (NaN compares equal to NaN there)."""
    return json.dumps(design.to_dict(), sort_keys=True, default=str)


def test_designs_on_a_cluster_equal_the_local_ones(dask_cluster):
    """``optimize`` with a band of 200 frequencies (its band checks in chunks) and ``optimize_conditions``
    (its local descents side by side): on two workers the same designs as here, history included."""
    import distributed

    from ofrf import BaseSine, quarter_car_1dof
    from ofrf.design import optimize, optimize_conditions

    lc, client = dask_cluster
    on = Compute(scheduler=lc.scheduler_address)
    car = quarter_car_1dof()
    args = (car, BaseSine(0.05, 7.6), {"b": (0.0, 4000.0)})
    kw = dict(starts=8, seed=0, band=np.linspace(2.0, 20.0, 200))
    here = optimize(*args, **kw)
    with distributed.get_task_stream(client) as stream:
        there = optimize(*args, compute=on, **kw)
    assert _tasks_named(stream, "_solve_task") >= 2
    assert str(here.status) == "converged", here.message
    assert _text(here) == _text(there)
    conds = [BaseSine(A, 7.6) for A in (0.01, 0.05, 0.1)]
    ckw = dict(combine="max", normalise=False, starts=8, local_starts=3, seed=1)
    here = optimize_conditions(car, conds, {"a": (0.0, 3000.0), "b": (0.0, 4000.0)}, **ckw)
    with distributed.get_task_stream(client) as stream:
        there = optimize_conditions(car, conds, {"a": (0.0, 3000.0), "b": (0.0, 4000.0)}, compute=on, **ckw)
    assert _tasks_named(stream, "_descend") == 3
    assert str(here.status) == "converged", here.message
    assert _text(here) == _text(there) and len(here.history) == 4


def test_a_design_step_on_a_cluster_fans_its_band_checks_out(tmp_path, dask_cluster):
    """A study whose one step is a design with a 200-frequency band, on two workers: the step is one task,
    its band checks run as tasks of their own on the cluster, and the step's record equals the local one."""
    import distributed

    from ofrf.studies.runner import run_study

    lc, client = dask_cluster
    study = tmp_path / "design.toml"
    study.write_text(f'''version = 1
name = "M2 design with a band"
model = {str(M2)!r}
set = {{ a = 1882.0 }}

[excitation]
type = "base_sine"
amplitude = 0.05
frequency = 7.6

[[step]]
name = "optimum"
kind = "design"
space = {{ b = [0, 4000] }}
output = "transmitted_force"
starts = 8
band = [2.0, 20.0, 200]
''', encoding="utf-8")
    here = run_study(study, tmp_path / "here", report=False)
    with distributed.get_task_stream(client) as stream:
        there = run_study(study, tmp_path / "there", report=False, compute=Compute(scheduler=lc.scheduler_address))
    assert _tasks_named(stream, "_compute") == 1 and _tasks_named(stream, "_solve_task") >= 2
    (a,), (b,) = here.steps, there.steps
    assert a.status.value == "converged", a.message
    assert (a.key, a.status, a.files, a.summary) == (b.key, b.status, b.files, b.summary)


def test_a_sweep_step_on_a_cluster_fans_its_chunks_out(tmp_path, dask_cluster):
    """A study whose one step is a 4 × 600 sweep, on two workers: the step is one task, its four chunks tasks
    of their own, and the step's files equal the local ones."""
    import distributed

    from ofrf.studies.runner import run_study

    lc, client = dask_cluster
    study = tmp_path / "sweep.toml"
    study.write_text(f'''version = 1
name = "M2 sweep"
model = {str(M2)!r}

[excitation]
type = "base_sine"
amplitude = 0.05
frequency = 7.6

[[step]]
name = "grid"
kind = "sweep"
grid = {{ a = [0, 4000, 4], frequency = [2, 20, 600] }}
''', encoding="utf-8")
    assert len(chunk_bounds((4, 600))) == 4
    here = run_study(study, tmp_path / "here", report=False)
    with distributed.get_task_stream(client) as stream:
        there = run_study(study, tmp_path / "there", report=False, compute=Compute(scheduler=lc.scheduler_address))
    assert _tasks_named(stream, "_compute") == 1 and _tasks_named(stream, "_solve_chunk") == 4
    (a,), (b,) = here.steps, there.steps
    assert (a.key, a.status, a.files, a.summary) == (b.key, b.status, b.files, b.summary) and a.files
