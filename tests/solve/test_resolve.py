"""The stable-response resolver (``steady_state(response=...)``) and the time-domain seed of failed HB points,
checked against the time domain."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.errors import OfrfError
from ofrf.excitation import Sine
from ofrf.model import sdof_nondimensional
from ofrf.files import load_model
from ofrf.solve import steady_state

from ..conftest import EXAMPLES

FINE = {"method": "time", "steps_per_period": 1024, "tol": 1e-12, "max_periods": 4000}


@pytest.fixture(scope="module")
def m1():
    return sdof_nondimensional(form="ab")


@pytest.fixture(scope="module")
def duffing():
    system, _ = load_model(EXAMPLES / "duffing.toml")
    return system


def test_stable_response_where_the_hb_orbit_is_unstable(m1):
    """M1 at (a, b) = (9, -1): HB's symmetric orbit is unstable; two mirror-image asymmetric orbits are stable,
    and the one reached from rest is the time domain's."""
    exc, vals = Sine(0.2, 1.0), {"a": 9.0, "b": -1.0}
    hb = steady_state(m1, exc, values=vals)
    assert hb.status[0].value == "unstable" and abs(hb.mean("displacement")[0]) < 1e-12
    st = steady_state(m1, exc, values=vals, response="stable")
    td = steady_state(m1, exc, values=vals, **FINE)
    assert st.status[0].value == "converged" and td.status[0].value == "converged"
    assert abs(st.mean("displacement")[0] - td.mean("displacement")[0]) < 1e-6
    assert abs(st.amplitude("transmitted_force")[0] - td.amplitude("transmitted_force")[0]) < 1e-6
    orbits = st.details["stable_orbits"][0]
    assert st.details["orbit_count"][0] == 2 == orbits.shape[0]
    assert orbits[0, 0, 0].real == pytest.approx(-orbits[1, 0, 0].real, rel=1e-8)
    assert "2 distinct stable orbits" in st.message[0] and "from rest" in st.message[0]
    # the orbit from rest, and the worst of the two (mirror images: equal amplitudes)
    fr = steady_state(m1, exc, values=vals, response="from-rest")
    assert abs(fr.mean("displacement")[0] - td.mean("displacement")[0]) < 1e-6
    worst = steady_state(m1, exc, values=vals, response="worst-stable", objective="transmitted_force")
    assert worst.status[0].value == "converged"
    assert worst.amplitude("transmitted_force")[0] == pytest.approx(td.amplitude("transmitted_force")[0], rel=1e-8)


def test_worst_stable_takes_the_larger_of_two_coexisting_orbits(duffing):
    """Duffing at W = 1.2, between its folds: two stable orbits (and an unstable one between them)."""
    exc = Sine(0.18, 1.2)
    st = steady_state(duffing, exc, response="stable", outputs=["displacement"])
    orbits = st.details["stable_orbits"][0]
    assert st.details["orbit_count"][0] == 2
    amps = 2 * np.abs(orbits[:, 0, 1])
    worst = steady_state(duffing, exc, response="worst-stable", outputs=["displacement"])
    assert worst.amplitude("displacement")[0] == pytest.approx(amps.max(), rel=1e-9)
    assert amps.min() < 0.5 < 2.0 < amps.max()
    # both are attractors: the time domain started 1 % off each returns to it
    for q in orbits:
        td = steady_state(duffing, exc, initial=q[None] * 1.01, outputs=["displacement"], **FINE)
        assert td.status[0].value == "converged"
        assert abs(td.amplitude("displacement")[0] - 2 * abs(q[0, 1])) < 1e-6 * 2 * abs(q[0, 1])


def test_the_duffing_band_where_hb_failed_is_solved(duffing):
    """W in [1.07, 1.115]: one orbit exists; HB from its own start and the amplitude continuation both fail
    there, the time-domain seed solves every point."""
    W = np.linspace(1.07, 1.115, 10)
    exc = Sine(0.18, W)
    raw = steady_state(duffing, exc, outputs=["displacement"], time_seed=False, neighbour_seed=False)
    assert sum(s.value == "failed" for s in raw.status) >= 8  # (what the seed is for)
    res = steady_state(duffing, exc, outputs=["displacement"], neighbour_seed=False)
    assert all(s.value == "converged" for s in res.status)
    assert sum("seeded by the time domain from rest" in m for m in res.message) >= 8
    td = steady_state(duffing, exc, outputs=["displacement"], **FINE)
    assert all(s.value == "converged" for s in td.status)
    err = np.abs(res.amplitude("displacement") - td.amplitude("displacement")) / td.amplitude("displacement")
    assert err.max() < 1e-6


def test_failed_points_of_a_sweep_are_reached_from_their_solved_neighbours(duffing):
    """W in [0.9, 1.115]: Newton fails at the top of the sweep; continuation from the nearest solved point of
    the batch (no time-domain seed) reaches every failed point, on the orbit the time domain finds."""
    W = np.linspace(0.9, 1.115, 24)
    exc = Sine(0.18, W)
    raw = steady_state(duffing, exc, outputs=["displacement"], time_seed=False, neighbour_seed=False)
    failed = [i for i, s in enumerate(raw.status) if s.value == "failed"]
    assert len(failed) >= 4
    res = steady_state(duffing, exc, outputs=["displacement"], time_seed=False)
    assert all(s.value == "converged" for s in res.status)
    assert all("reached by continuation from the solved point" in res.message[i] for i in failed)
    td = steady_state(duffing, exc, outputs=["displacement"], **FINE)
    assert all(s.value == "converged" for s in td.status)
    err = np.abs(res.amplitude("displacement") - td.amplitude("displacement")) / td.amplitude("displacement")
    assert err.max() < 1e-6


@pytest.mark.parametrize("kwargs, match", [
    ({"response": "best"}, "unknown response 'best'"),
    ({"response": "stable", "method": "time"}, "needs harmonic balance"),
    ({"response": "stable", "stability": False}, "needs the stability check"),
    ({"response": "worst-stable", "objective": "nope"}, "objective must be one of the outputs"),
])
def test_bad_response_options(m1, kwargs, match):
    with pytest.raises(OfrfError, match=match) as info:
        steady_state(m1, Sine(0.2, 1.0), **kwargs)
    assert "\n" not in str(info.value)


def test_from_rest_where_the_time_domain_diverges_holds_no_numbers(m1):
    """A softening M1 (b = -1) driven hard: from rest the response escapes. The status says so and the
    point carries NaN, never the zeros of an aborted integration."""
    r = steady_state(m1, Sine(5.0, 1.0), values={"a": [1.0, 9.0], "b": -1.0}, response="from-rest")
    assert [s.value for s in r.status] == ["diverging", "diverging"]
    assert np.all(np.isnan(r.amplitude("transmitted_force"))) and np.all(np.isnan(r.dof_harmonics))


def test_a_combined_result_has_the_whole_batch_whatever_piece_comes_first(m1):
    """Pieces solved on a subset carry the subset's values; the combination must carry the batch's (a
    refinement listed its subset first, and a design's band check got 23 points back for 34)."""
    from ofrf.solve.resolve import _combine

    a = np.linspace(0.5, 3.0, 6)
    exc = Sine(0.2, 1.0)
    full = steady_state(m1, exc, values={"a": a, "b": -0.5 * np.ones(6)}, harmonics=5)
    sub = steady_state(m1, exc, values={"a": a[:2], "b": -0.5 * np.ones(2)}, harmonics=5)
    out = _combine(6, [(sub, np.arange(2), np.arange(2)), (full, np.arange(2, 6), np.arange(2, 6))], [""] * 6, {})
    assert out.size == 6
    assert np.array_equal(out.values["a"], a)
    assert np.array_equal(out.dof_harmonics[:2], sub.dof_harmonics)
    assert np.array_equal(out.dof_harmonics[2:], full.dof_harmonics[2:])
