"""Rides on ISO 8608 random roads against the closed form ``∫ |H(jω)|² S(ω) dω`` of the linear quarter car.

The closed form is computed here independently of the ride code: the transfer functions from the road to
the body acceleration and to the tyre force straight from the model's ``M, C, K`` (one complex solve per
frequency), integrated against the ISO 8608 PSD (``Gd(f/v)/v`` in the time domain at speed ``v``) on a
dense logarithmic grid by the trapezoidal rule.
"""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.status import Status
from ofrf.vehicle import SpeedProfile, iso8608_road, quarter_car_2dof, simulate_ride
from ofrf.vehicle.ride import static_wheel_loads
from ofrf.vehicle.roads import iso8608_psd

SPEED = 20.0  # m/s
BAND = (0.011, 2.83)  # cycle/m, ISO 8608's band (iso8608_road's default)


def transfer(car, omega):
    """Road displacement → (body acceleration, dynamic tyre force), ``(F,)`` complex each."""
    num = car.numeric()
    M, C, K = num.M[0], num.C[0], num.K[0]
    kt = car.parameter("kt").value
    ct = car.parameter("ct").value if "ct" in car.parameter_names else 0.0
    zs, zu = car.dofs.index("zs"), car.dofs.index("zu")
    acc, force = [], []
    for w in np.atleast_1d(omega):
        b = np.zeros(len(car.dofs), dtype=complex)
        b[zu] = kt + 1j * w * ct
        q = np.linalg.solve(-(w**2) * M + 1j * w * C + K, b)
        acc.append(-(w**2) * q[zs])
        force.append((kt + 1j * w * ct) * (1.0 - q[zu]))
    return np.array(acc), np.array(force)


def closed_form(car):
    """RMS body acceleration (m/s²) and dynamic tyre load over the static load on a class-C road."""
    f = np.geomspace(SPEED * BAND[0], SPEED * BAND[1], 100_001)
    acc, force = transfer(car, 2 * np.pi * f)
    g = iso8608_psd(f / SPEED, "C") / SPEED  # m²/Hz, one-sided, in time at speed v
    load = static_wheel_loads(car)["zr"]
    return (float(np.sqrt(np.trapezoid(np.abs(acc) ** 2 * g, f))),
            float(np.sqrt(np.trapezoid(np.abs(force) ** 2 * g, f))) / load)


def discrete_sum(car, road):
    """The same mean squares over the road's own cosines, ``Σ |H(ω_k)|² a_k²/2``."""
    acc, force = transfer(car, 2 * np.pi * road.n * SPEED)
    load = static_wheel_loads(car)["zr"]
    return (float(np.sqrt(np.sum(np.abs(acc) ** 2 * road.amplitude**2 / 2))),
            float(np.sqrt(np.sum(np.abs(force) ** 2 * road.amplitude**2 / 2))) / load)


KEYS = ("body_acceleration_rms", "dynamic_tyre_load_ratio_zr")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_periodic_class_c_road_gives_the_closed_form(seed):
    """A road of the harmonics of 400 m settles to a periodic ride at 20 m/s: its window of whole periods
    holds the road's discrete spectrum exactly, so the metrics equal ``Σ |H|² a²/2`` to the integration and
    settling error, and the closed form to the band's discretisation (measured 4e-5)."""
    car = quarter_car_2dof()
    road = iso8608_road("C", length=SPEED * 70.0, seed=seed, period=400.0)
    assert road.timing().kind == "periodic"
    r = simulate_ride(car, road, SpeedProfile(SPEED, ramp=0.0), duration="auto", contact="bilateral")
    assert r.status is Status.CONVERGED and r.kind == "periodic" and r.period == pytest.approx(20.0)
    m, err = r.metrics(), r.metric_errors()
    exact, spectrum = closed_form(car), discrete_sum(car, road)
    for key, cf, ds in zip(KEYS, exact, spectrum):
        assert err[key] < 1e-4, key  # the window's first and last periods agree
        assert m[key] == pytest.approx(ds, rel=max(err[key], 2e-5)), key  # (RK4 and settling: ~1e-5)
        assert m[key] == pytest.approx(cf, rel=1e-4), key  # the acceptance: within 2 %, measured 4e-5


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_log_spaced_class_c_road_gives_the_closed_form_within_the_stated_error(seed):
    """The default road (400 log-spaced cosines, never repeating): a 60-s ride's metrics differ from the
    closed form by the statistical error of a finite record, and :meth:`metric_errors` (twice the standard
    error of batch means) bounds that difference (measured: 1–7 % against stated 10–27 %, conservative:
    the road's cosines have fixed amplitudes, so its mean squares converge faster than a Gaussian record's)."""
    car = quarter_car_2dof()
    road = iso8608_road("C", length=SPEED * 60.0 + 50.0, seed=seed)
    r = simulate_ride(car, road, SpeedProfile(SPEED, ramp=0.0), duration=60.0, contact="bilateral")
    assert r.status is Status.CONVERGED and r.kind == "random"
    m, err = r.metrics(), r.metric_errors()
    for key, cf in zip(KEYS, closed_form(car)):
        assert abs(m[key] / cf - 1) <= err[key], key
        assert 0 < err[key] < 0.5, key


def test_the_grid_evaluation_of_a_random_road_equals_the_pointwise_sum_far_along_it():
    road = iso8608_road("C", length=50.0, seed=5, coherence=0.4, components=300)
    for x0 in (0.0, 3987.25):
        for track in ("left", "right"):
            z, dz = road.on_grid(x0, 0.0037, 3000, track)
            ze, dze = road.profile_and_slope(x0 + 0.0037 * np.arange(3000), track)
            assert np.abs(z - ze).max() < 1e-12 * ze.std() * 1e3 and np.abs(dz - dze).max() < 1e-9 * dze.std()
