"""The strategy contract (SteadyStateMethod, RawSolution), the forcing helpers, the shared equations of motion
and the status helpers."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from ofrf.errors import SolverOptionError
from ofrf.excitation import BaseSine
from ofrf.solve import HarmonicBalance, RawSolution, SteadyStateMethod, TimeDomain, steady_state
from ofrf.solve.forcing import forcing_coefficients, input_derivative_coefficients, input_samples
from ofrf.solve.time_domain import equations_of_motion
from ofrf.status import Status, worst_status


def _problem(m2, w=(5.0, 7.6, 12.0)):
    numeric = m2.numeric()
    numeric = numeric.take(np.zeros(len(w), dtype=int))
    return numeric, BaseSine(0.05, np.array(w)).spectrum(numeric)


def test_strategies_meet_the_contract_and_return_one_representation(m2):
    numeric, spectrum = _problem(m2)
    hb = HarmonicBalance(harmonics=5).solve(numeric, spectrum)
    td = TimeDomain(steps_per_period=64, harmonics=8).solve(numeric, spectrum)
    assert isinstance(HarmonicBalance(), SteadyStateMethod) and isinstance(TimeDomain(), SteadyStateMethod)
    assert not isinstance("hb", SteadyStateMethod)
    assert isinstance(hb, RawSolution) and isinstance(td, RawSolution)
    assert hb.samples is None and hb.dof_harmonics.shape == (3, 1, 6) and hb.harmonics == 5
    assert td.dof_harmonics is None and td.samples.shape == (3, 2, 64) and td.harmonics == 8
    assert hb.size == td.size == 3 and td.floquet_multipliers is None and hb.floquet_multipliers.shape == (3, 2)
    assert all(s is Status.CONVERGED for s in hb.status) and all(s is Status.CONVERGED for s in td.status)
    with pytest.raises(dataclasses.FrozenInstanceError):
        hb.harmonics = 3  # type: ignore[misc]


def _raw(**changes):
    fields = dict(harmonics=2, status=np.array([Status.CONVERGED], dtype=object), message=("ok",),
                  harmonics_used=np.array([2]), residual=np.zeros(1), iterations=np.ones(1, dtype=int),
                  floquet_multipliers=None, dof_harmonics=np.zeros((1, 1, 3), dtype=complex))
    fields.update(changes)
    return RawSolution(**fields)


@pytest.mark.parametrize("changes, match", [
    (dict(samples=np.zeros((1, 2, 8))), "exactly one of dof_harmonics and samples"),
    (dict(dof_harmonics=None), "exactly one of dof_harmonics and samples"),
    (dict(dof_harmonics=np.zeros((1, 1, 4), dtype=complex)), r"shape \(B, n, 3\)"),
    (dict(dof_harmonics=None, samples=np.zeros((1, 2, 4))), r"S > 4"),
    (dict(harmonics=-1), "non-negative integer"),
    (dict(message=("a", "b")), r"message must have one entry per point \(1\), got 2"),
])
def test_raw_solution_checks_its_shapes(changes, match):
    assert _raw().size == 1
    with pytest.raises(SolverOptionError, match=match):
        _raw(**changes)


def test_raw_solution_fields_are_keyword_only():
    with pytest.raises(TypeError):
        RawSolution(2, np.array([Status.CONVERGED], dtype=object), ("ok",), np.array([2]),  # type: ignore[misc]
                    np.zeros(1), np.ones(1), None)


@dataclasses.dataclass(frozen=True)
class _Wrapped:
    """A third-party strategy: harmonic balance at H = 5 behind the protocol."""

    name = "wrapped"

    def solve(self, numeric, spectrum, initial=None, chain=None):
        return HarmonicBalance(harmonics=5).solve(numeric, spectrum, initial, chain)


def test_any_steady_state_method_runs_through_steady_state(m2):
    exc = BaseSine(0.05, np.array([5.0, 7.6]))
    ref = steady_state(m2, exc, method=HarmonicBalance(harmonics=5))
    res = steady_state(m2, exc, method=_Wrapped())
    assert res.method == "wrapped" and list(res.status) == list(ref.status) and res.message == ref.message
    np.testing.assert_array_equal(res.dof_harmonics, ref.dof_harmonics)
    for name in ref.output_names:
        np.testing.assert_array_equal(res.output_harmonics[name], ref.output_harmonics[name])
    with pytest.raises(SolverOptionError, match="needs harmonic balance"):
        steady_state(m2, exc, method=_Wrapped(), response="stable")
    with pytest.raises(SolverOptionError, match="unknown method"):
        steady_state(m2, exc, method=HarmonicBalance)  # the class, not a configured object


def test_forcing_of_a_base_sine_is_the_inertial_force(m2):
    """Quarter car under a base sine: the generalised force is ``m ω² Yb`` at the first harmonic only."""
    numeric, spectrum = _problem(m2)
    w = spectrum.omega
    m = numeric.M[:, 0, 0]
    F = forcing_coefficients(spectrum, numeric, 3)
    assert F.shape == (3, 1, 4)
    np.testing.assert_allclose(2 * np.abs(F[:, 0, 1]), m * w**2 * 0.05, rtol=1e-14)
    assert not F[:, :, [0, 2, 3]].any()
    dU = input_derivative_coefficients(spectrum, 2, 2)
    np.testing.assert_allclose(dU[:, 0, 1], -(w**2) * spectrum.U[:, 0, 1], rtol=1e-15)


def test_input_samples_are_the_sine_and_its_derivatives():
    from ofrf.model import quarter_car_1dof

    numeric = quarter_car_1dof().numeric()
    spectrum = BaseSine(2.0, 3.0, phase=0.4).spectrum(numeric)
    theta = np.linspace(0.0, 2 * np.pi, 9)
    for order, expect in enumerate((2.0 * np.sin(theta + 0.4), 6.0 * np.cos(theta + 0.4),
                                    -18.0 * np.sin(theta + 0.4))):
        np.testing.assert_allclose(input_samples(spectrum, theta, order)[0, :, 0], expect, atol=1e-13)


def test_equations_of_motion_one_state_and_many():
    Minv = np.linalg.inv(np.array([[2.0, 0.0], [0.0, 1.0]]))
    C = np.array([[0.3, -0.1], [-0.1, 0.2]])
    K = np.array([[4.0, -1.0], [-1.0, 3.0]])
    rng = np.random.default_rng(1)
    q, dq, f = rng.normal(size=(3, 5, 2))

    def cubic(q, dq):
        return 0.5 * q**3

    acc = equations_of_motion(q, dq, f, Minv=Minv, C=C, K=K, nonlinear=cubic)
    expect = np.stack([Minv @ (f[i] - C @ dq[i] - K @ q[i] - 0.5 * q[i] ** 3) for i in range(5)])
    np.testing.assert_allclose(acc, expect, rtol=1e-13)
    one = equations_of_motion(q[0], dq[0], f[0], Minv=Minv, C=C, K=K)
    np.testing.assert_allclose(one, Minv @ (f[0] - C @ dq[0] - K @ q[0]), rtol=1e-13)


def test_status_is_ok_and_worst():
    assert [s for s in Status if s.is_ok] == [Status.CONVERGED]
    assert all(s.valid for s in Status if s.is_ok)
    for a, b in itertools.product(Status, repeat=2):
        assert Status.worst([a, b.value]) is worst_status([a, b]) is max(a, b, key=lambda s: s.severity)
    assert Status.worst([]) is Status.CONVERGED
    with pytest.raises(ValueError):
        Status.worst(["fine"])
