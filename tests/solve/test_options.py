"""Method options and input validation of steady_state."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.errors import ExcitationError, SolverOptionError
from ofrf.excitation import BaseSine, Multitone, Sine
from ofrf.solve import HarmonicBalance, TimeDomain, steady_state


@pytest.mark.parametrize(
    "kw, fragment",
    [
        (dict(method="newton"), "unknown method 'newton'"),
        (dict(harmonicz=3), "unknown option 'harmonicz' for method 'hb'"),
        (dict(method="time", harmonic_tol=1e-3), "unknown option 'harmonic_tol' for method 'time'"),
        (dict(harmonics=0), "harmonics must be a positive integer"),
        (dict(harmonics="many"), "harmonics must be a positive integer"),
        (dict(tol=2.0), "tol must be in (0, 1)"),
        (dict(continuation="arc"), "continuation must be"),
        (dict(method="time", steps_per_period=20, harmonics=16), "needs steps_per_period > 32"),
        (dict(method="time", start="moon"), "start must be 'rest' or 'linear'"),
        (dict(method=HarmonicBalance(), harmonics=3), "set them on the object"),
    ],
)
def test_bad_options(m2, kw, fragment):
    with pytest.raises(SolverOptionError) as info:
        steady_state(m2, BaseSine(0.05, 7.6), **kw)
    assert fragment in str(info.value)


def test_strategy_objects(m2):
    a = steady_state(m2, BaseSine(0.05, 7.6), method=HarmonicBalance(harmonics=3))
    assert a.harmonics_used[0] == 3
    b = steady_state(m2, BaseSine(0.05, 7.6), method=TimeDomain(steps_per_period=64, harmonics=8))
    assert b.harmonics().shape == (1, 9)


def test_excitation_validation(m2, m1_ab):
    with pytest.raises(ExcitationError, match="BaseSine needs a displacement input"):
        steady_state(m1_ab, BaseSine(0.05, 1.0))
    with pytest.raises(ExcitationError, match="unknown input 'road'"):
        steady_state(m2, BaseSine(0.05, 7.6, input="road"))
    with pytest.raises(ExcitationError, match="frequency must be positive"):
        Sine(1.0, -2.0)
    with pytest.raises(ExcitationError, match="amplitude must be a number"):
        Sine("big", 1.0)
    with pytest.raises(ExcitationError, match="not commensurate"):
        Multitone([1, 1], [1.0, np.pi])
    with pytest.raises(ExcitationError, match="convention must be"):
        BaseSine(0.05, 7.6, convention="legacy")
    with pytest.raises(ExcitationError, match="does not match"):
        steady_state(m2, BaseSine(np.array([0.01, 0.02]), 7.6), values={"a": np.zeros(3)})
    with pytest.raises(SolverOptionError, match="cannot represent an input with harmonic 3"):
        steady_state(m1_ab, Multitone([0.1, 0.1], [1.0, 3.0]), harmonics=2)


def test_shapes_never_squeezed(m2):
    r = steady_state(m2, BaseSine(0.05, 7.6))
    assert r.amplitude("transmitted_force").shape == (1,)
    assert r.dof_harmonics.ndim == 3
    assert len(r) == 1
    ds = r.to_xarray()
    assert ds["transmitted_force"].dims == ("point", "harmonic")
    assert "converged" in repr(r)


@pytest.mark.parametrize("method", ["hb", "time"])
def test_selected_outputs(m2, method):
    """``outputs=`` computes the outputs asked for, in that order, equal to the full result's; the others are
    absent with a clear error, and the dof harmonics are unchanged."""
    from ofrf.errors import ModelError

    vals = {"a": np.array([0.0, 1882.0, 4000.0]), "b": np.array([0.0, 1641.0, 800.0])}
    full = steady_state(m2, BaseSine(0.05, 7.6), method=method, values=vals)
    part = steady_state(m2, BaseSine(0.05, 7.6), method=method, values=vals,
                        outputs=["relative_displacement", "transmitted_force", "relative_displacement"])
    assert part.output_names == ("relative_displacement", "transmitted_force")
    for name in part.output_names:
        assert np.array_equal(part.harmonics(name), full.harmonics(name), equal_nan=True)
    assert np.array_equal(part.dof_harmonics, full.dof_harmonics, equal_nan=True)
    assert [s.value for s in part.status] == [s.value for s in full.status]
    assert part.harmonics().shape == full.harmonics("relative_displacement").shape  # (default: the first asked)
    with pytest.raises(ModelError, match="output 'body_acceleration' was not computed"):
        part.amplitude("body_acceleration")
    none = steady_state(m2, BaseSine(0.05, 7.6), method=method, values=vals, outputs=[])
    assert none.output_names == () and np.array_equal(none.dof_harmonics, full.dof_harmonics, equal_nan=True)
    with pytest.raises(ModelError, match="no output was computed"):
        none.amplitude()
    assert "converged" in repr(none)


def test_selected_outputs_errors(m2):
    from ofrf.errors import ModelError

    with pytest.raises(ModelError, match="unknown output 'force'"):
        steady_state(m2, BaseSine(0.05, 7.6), outputs=["force"])
    with pytest.raises(ModelError, match="outputs must be a list of output names"):
        steady_state(m2, BaseSine(0.05, 7.6), outputs="transmitted_force")
    with pytest.raises(ModelError, match="outputs must be a list of output names"):
        steady_state(m2, BaseSine(0.05, 7.6), outputs=3)
