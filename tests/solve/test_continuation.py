"""Arclength continuation: folds against closed form, stability against the time domain, branch points,
period doubling against shooting, both residual paths, batches, output formats and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ofrf.errors import OfrfError
from ofrf.excitation import Sine
from ofrf.model import Input, Output, PolynomialSystem, Term, sdof_nondimensional
from ofrf.solve import steady_state
from ofrf.solve.continuation import continue_branch, continue_branches, switch_branch
from ofrf.status import Status

from ..conftest import EXAMPLES, run_cli

C, G, F = 0.05, 0.1, 0.18  # the Duffing case: q'' + 0.05 q' + q + 0.1 q³ = 0.18 sin(W t)


def duffing(g: str | float = "g", c: float = C) -> PolynomialSystem:
    from ofrf.model import Parameter

    return PolynomialSystem(
        dofs=("q",), mass=1.0, damping="c", stiffness=1.0,
        inputs=(Input("u", kind="force", forcing={"q": 1.0}),),
        terms=(Term(g, displacement={"q": 3}),),
        outputs=(Output("q", displacement={"q": 1}),),
        parameters=(Parameter("c", c), Parameter("g", G), Parameter("ginv", 1.0 / G)),
    )


def one_harmonic_folds() -> list[float]:
    """Folds of the one-harmonic Duffing response, from the cubic in s = A² having a double root.

    (1 - W² + ¾ g s)² s + (c W)² s = F²: the discriminant of that cubic in s vanishes at a fold.
    """
    def disc(W: float) -> float:
        p, q, r = 1 - W * W, 0.75 * G, (C * W) ** 2
        a, b, c, d = q * q, 2 * p * q, p * p + r, -F * F
        return 18 * a * b * c * d - 4 * b**3 * d + b * b * c * c - 4 * a * c**3 - 27 * a * a * d * d

    W = np.linspace(1.0, 1.5, 2001)
    D = np.array([disc(w) for w in W])
    return sorted(brentq(disc, W[i], W[i + 1], xtol=1e-15) for i in np.flatnonzero(D[:-1] * D[1:] < 0))


@pytest.fixture(scope="module")
def branch7():
    return continue_branch(duffing(), Sine(F, 0.5), "frequency", (0.5, 1.6), harmonics=7)


def test_one_harmonic_folds_match_the_closed_form():
    br = continue_branch(duffing(), Sine(F, 0.5), "frequency", (0.5, 1.6), harmonics=1)
    folds = sorted(p.parameter for p in br.special("fold"))
    exact = one_harmonic_folds()
    assert len(folds) == 2 and len(exact) == 2
    assert np.max(np.abs(np.array(folds) - exact)) < 1e-8
    assert br.values[0] == 0.5 and br.values[-1] == 1.6
    assert br.end_status[1].value == "converged"


def test_folds_converge_in_harmonics_and_do_not_depend_on_the_step(branch7):
    folds7 = sorted(p.parameter for p in branch7.special("fold"))
    fine = continue_branch(duffing(), Sine(F, 0.5), "frequency", (0.5, 1.6), harmonics=7, max_step=0.01)
    assert np.max(np.abs(np.sort([p.parameter for p in fine.special("fold")]) - folds7)) < 1e-9
    h11 = continue_branch(duffing(), Sine(F, 0.5), "frequency", (0.5, 1.6), harmonics=11)
    assert np.max(np.abs(np.sort([p.parameter for p in h11.special("fold")]) - folds7)) < 1e-6
    # at a fold one Floquet multiplier is +1 (to the monodromy's RK4 accuracy)
    for p in branch7.special("fold"):
        assert np.min(np.abs(p.multipliers - 1.0)) < 1e-4


def test_middle_branch_unstable_outer_branches_stable(branch7):
    br = branch7
    i_up, i_lo = sorted(p.index for p in br.special("fold"))
    mid = slice(i_up + 2, i_lo)  # strictly between the folds along the arclength
    mu = br.floquet_multipliers
    assert not br.stable[mid].any()
    # one real multiplier outside the unit circle on the middle branch, the other inside
    outside = (np.abs(mu[mid]) > 1 + 1e-6).sum(axis=1)
    assert np.all(outside == 1)
    big = mu[mid][np.abs(mu[mid]) > 1]
    assert np.all(np.abs(big.imag) < 1e-9) and np.all(big.real > 1)
    assert br.stable[: i_up - 1].all() and br.stable[i_lo + 2:].all()
    assert [s.value for s in br.status[mid]] == ["unstable"] * len(br.status[mid])


@pytest.mark.parametrize("target, side", [(0.8, "single"), (1.2, "upper"), (1.2, "lower"), (1.4, "single")])
def test_stable_branches_equal_the_time_domain(target, side):
    """Two points on each stable branch: the time domain (compiled RK4, 1024 steps per period), started
    1 % off the branch's orbit (or from rest where only one orbit exists), settles on it."""
    br = continue_branch(duffing(), Sine(F, 0.5), "frequency", (0.5, 1.6), harmonics=11)
    amp = br.amplitude("q")
    near = np.flatnonzero(np.abs(br.values - target) < 0.01)
    pick = near[np.argmax(amp[near])] if side == "upper" else near[np.argmin(amp[near])]
    assert br.stable[pick]
    W = float(br.values[pick])
    init = None if side == "single" else br.dof_harmonics[pick][None] * 1.01
    td = steady_state(duffing(), Sine(F, W), method="time", initial=init, steps_per_period=1024, harmonics=11,
                      tol=1e-12, max_periods=4000)
    assert td.status[0].value == "converged"
    assert abs(td.amplitude("q")[0] - amp[pick]) < 1e-6 * amp[pick]


def test_both_directions_from_a_start_inside(branch7):
    both = continue_branch(duffing(), Sine(F, 1.0), "frequency", (0.5, 1.6), start=1.0, harmonics=7)
    assert both.values[0] == pytest.approx(0.5, abs=0) and both.values[-1] == pytest.approx(1.6, abs=0)
    f1 = np.sort([p.parameter for p in both.special("fold")])
    f0 = np.sort([p.parameter for p in branch7.special("fold")])
    assert np.max(np.abs(f1 - f0)) < 1e-9
    assert np.all(np.diff(both.arclength) > 0)


def test_symmetry_breaking_branch_point_and_switch():
    """M1 (a (y' + b y)³, b = -1, Sine(0.2, 1)): the symmetric orbit loses stability at a branch point in a;
    the bifurcated (asymmetric) orbits are mirror images, stable, and the one reached from rest is the time
    domain's orbit."""
    m1 = sdof_nondimensional(form="ab")
    br = continue_branch(m1, Sine(0.2, 1.0), "a", (0.0, 10.0), values={"b": -1.0}, harmonics=22)
    bps = br.special("branch-point")
    assert len(bps) == 1 and not br.special("fold")
    bp = bps[0]
    assert 7.6 < bp.parameter < 7.8
    assert np.min(np.abs(bp.multipliers - 1.0)) < 1e-4
    assert br.stable[br.values < bp.parameter - 0.05].all() and not br.stable[br.values > bp.parameter + 0.05].any()
    halves = switch_branch(br, bp, span=(0.0, 10.0))
    assert len(halves) == 2
    means = []
    for h in halves:
        assert h.values[-1] == 10.0 and h.stable[1:].all()
        means.append(h.dof_harmonics[-1, 0, 0].real)
        assert not h.special("fold")
    assert means[0] == pytest.approx(-means[1], rel=1e-8) and abs(means[0]) > 0.05
    td = steady_state(m1, Sine(0.2, 1.0), values={"a": 10.0, "b": -1.0}, method="time", steps_per_period=1024,
                      harmonics=22, tol=1e-12, max_periods=4000)
    assert td.status[0].value == "converged"
    same = halves[int(np.argmin([abs(m - td.mean("displacement")[0]) for m in means]))]
    assert abs(same.dof_harmonics[-1, 0, 0].real - td.mean("displacement")[0]) < 1e-6
    assert abs(same.amplitude("transmitted_force")[-1] - td.amplitude("transmitted_force")[0]) < 1e-6


def _escape() -> PolynomialSystem:
    return PolynomialSystem(
        dofs=("x",), mass=1.0, damping=0.1, stiffness=1.0,
        inputs=(Input("u", kind="force", forcing={"x": 1.0}),),
        terms=(Term(-1.0, displacement={"x": 2}),),
        outputs=(Output("x", displacement={"x": 1}),),
    )


def _one_period(point, w, accel, jacobian):
    """One period of a one-dof orbit and of its variational equation, by DOP853 (rtol 1e-12) from the state
    of a special point's HB orbit at t = 0: (start state, end state, monodromy Φ, ∮ tr A dt).

    ``accel(t, x, v, F)`` is the hand-written acceleration at the point's parameter ``F`` (the forcing
    amplitude), ``jacobian(x, v)`` the state matrix of the variational equation.
    """
    Q = point.dof_harmonics[0]
    k = np.arange(Q.size)
    start = np.array([(Q[0] + 2 * np.sum(Q[1:])).real, (2 * np.sum(1j * k[1:] * w * Q[1:])).real])
    Fa = point.parameter

    def rhs(t, z):
        x, v = z[0], z[1]
        A = jacobian(x, v)
        return np.concatenate([[v, accel(t, x, v, Fa)], (A @ z[2:6].reshape(2, 2)).ravel(), [A[0, 0] + A[1, 1]]])

    sol = solve_ivp(rhs, (0.0, 2 * np.pi / w), np.concatenate([start, np.eye(2).ravel(), [0.0]]), method="DOP853",
                    rtol=1e-12, atol=1e-13)
    end = sol.y[:, -1]
    return start, end[:2], end[2:6].reshape(2, 2), end[6]


def test_period_doubling_of_the_escape_equation():
    """Thompson's escape equation x'' + 0.1 x' + x - x² = F sin(0.85 t) (J. M. T. Thompson, "Chaotic
    phenomena triggering the escape from a potential well", Proc. R. Soc. Lond. A 421 (1989) 195-225): the
    period-one orbit goes round two folds in F and then loses stability by a flip (period doubling).
    The reference F = 0.100501 was computed independently by shooting (DOP853, rtol 1e-12, bisection on
    det(Φ + I)); here the located point is also checked by a hand-written variational integration."""
    br = continue_branch(_escape(), Sine(0.01, 0.85), "amplitude", (0.01, 0.11), harmonics=20)
    pds = br.special("period-doubling")
    assert len(pds) == 1 and len(br.special("fold")) == 2
    pd = pds[0]
    assert abs(pd.parameter - 0.100501) < 1e-4
    # independent check: the monodromy of the located orbit by DOP853 has a multiplier at -1
    w = 0.85
    start, end, Phi, _ = _one_period(pd, w, lambda t, x, v, Fa: Fa * np.sin(w * t) - 0.1 * v - x + x * x,
                                     lambda x, v: np.array([[0.0, 1.0], [-1.0 + 2.0 * x, -0.1]]))
    assert np.all(np.abs(end - start) < 1e-8)  # the HB orbit is periodic
    mu = np.linalg.eigvals(Phi)
    assert np.min(np.abs(mu + 1.0)) < 1e-4
    # its companion multiplier: det Φ = exp(-0.1 T)
    assert np.prod(mu).real == pytest.approx(np.exp(-0.1 * 2 * np.pi / w), rel=1e-8)


def test_compiled_and_rebuilding_residual_paths_agree():
    """Continuation in the cubic coefficient: ``g`` enters polynomially (compiled corrector); ``1/ginv``
    does not (the arrays are rebuilt at every iterate). Both end on the HB solution at the bound."""
    exc = Sine(F, 1.2)
    fast = continue_branch(duffing("g"), exc, "g", (0.0, 0.3), harmonics=9)
    slow = continue_branch(duffing("1/ginv"), exc, "ginv", (1.0 / 0.3, 30.0), start=10.0, harmonics=9,
                           direction="backward")
    assert fast.values[-1] == 0.3 and slow.values[-1] == pytest.approx(1 / 0.3, rel=1e-15)
    hb = steady_state(duffing(), exc, values={"g": 0.3}, harmonics=9)
    ref = hb.amplitude("q")[0]
    assert abs(fast.amplitude("q")[-1] - ref) < 1e-9 * ref
    assert abs(slow.amplitude("q")[-1] - ref) < 1e-9 * ref


def test_compiled_march_equals_the_python_loop(monkeypatch):
    """The compiled stepping loop (resumed when its output rows are full) takes the same steps as the
    Python loop over batched corrector calls."""
    from ofrf.solve import continuation as cont

    exc = Sine(F, 0.5)
    args = (duffing(), exc, "frequency", (0.5, 1.6))
    compiled = continue_branch(*args, harmonics=5)
    monkeypatch.setattr(cont, "_MARCH_CAPACITY", 7)  # many resumed calls
    resumed = continue_branch(*args, harmonics=5)
    monkeypatch.setattr(cont, "_march_compiled", cont._march_python)
    python = continue_branch(*args, harmonics=5)
    for other in (resumed, python):
        assert len(other) == len(compiled) > 100
        assert np.max(np.abs(other.values - compiled.values)) < 1e-12
        assert np.max(np.abs(other.amplitude("q") - compiled.amplitude("q"))) < 1e-10
        assert [(p.kind, round(p.parameter, 9)) for p in other.special_points] == [
            (p.kind, round(p.parameter, 9)) for p in compiled.special_points]
        assert other.end_message == compiled.end_message


@pytest.mark.parametrize("path", ["compiled", "python"])
def test_a_branch_ends_at_max_points_or_fails_below_min_step(monkeypatch, path):
    from ofrf.solve import continuation as cont

    if path == "python":
        monkeypatch.setattr(cont, "_march_compiled", cont._march_python)
    args = (duffing(), Sine(F, 0.5), "frequency", (0.5, 1.6))
    short = continue_branch(*args, harmonics=5, max_points=20)
    assert len(short) == 20 and short.end_status[1] is Status.CONVERGED
    assert short.end_message[1] == "stopped after max_points=20 points"
    # no step can turn by less than 1e-5 rad above min_step: the lane stops, failed, at its start
    stuck = continue_branch(*args, harmonics=5, max_turn=1e-5, min_step=1e-4)
    assert len(stuck) == 1 and stuck.end_status[1] is Status.FAILED
    assert stuck.end_message[1].startswith("step fell below min_step=0.0001 at 0.5 ")


def test_a_batch_of_branches_equals_branches_one_by_one():
    exc = Sine(F, 0.5)
    both = continue_branches(duffing(), exc, "frequency", (0.5, 1.6), values={"c": [0.05, 0.08]}, harmonics=5)
    assert len(both) == 2
    for c, br in zip((0.05, 0.08), both):
        one = continue_branch(duffing(), exc, "frequency", (0.5, 1.6), values={"c": c}, harmonics=5)
        assert br.fixed["c"] == c
        assert len(br) == len(one)
        assert np.max(np.abs(br.amplitude("q") - one.amplitude("q"))) < 1e-10
        assert [p.kind for p in br.special_points] == [p.kind for p in one.special_points]


def test_outputs_netcdf_json_and_plot(branch7, tmp_path):
    from ofrf.solve.sweep import read_netcdf

    ds = branch7.to_xarray()
    assert ds["q"].dims == ("point", "harmonic") and ds.sizes["point"] == len(branch7)
    assert set(np.unique(ds["status"].values)) == {"converged", "unstable"}
    path = branch7.write(tmp_path / "b.nc")
    back = read_netcdf(path)
    assert np.allclose(back["q"].values, ds["q"].values, rtol=0, atol=0)
    kinds = [p["kind"] for p in json.loads(back.attrs["special_points"])]
    assert kinds == ["fold", "fold"]
    data = json.loads(branch7.write(tmp_path / "b.json").read_text())
    assert data["points"] == len(branch7) and len(data["amplitude"]) == len(branch7)
    import matplotlib

    matplotlib.use("Agg")
    ax = branch7.plot("q")
    styles = {line.get_linestyle() for line in ax.get_lines()}
    assert {"-", "--"} <= styles
    with pytest.raises(OfrfError, match="no such|not computed"):
        branch7.amplitude("nope")


@pytest.mark.parametrize("kwargs, match", [
    ({"parameter": "zz"}, "unknown continuation parameter 'zz'"),
    ({"span": (1.0, 1.0)}, "lo < hi"),
    ({"span": (0.0, 1.0)}, "frequency must be positive"),
    ({"step": 0.0}, "step must be a positive number"),
    ({"max_step": -1.0}, "max_step must be a positive number"),
    ({"start": 2.0}, "outside the span"),
    ({"harmonics": 0}, "harmonics must be a positive integer"),
])
def test_bad_input_is_a_one_line_error(kwargs, match):
    args = {"parameter": "frequency", "span": (0.5, 1.6)}
    args.update(kwargs)
    with pytest.raises(OfrfError, match=match) as info:
        continue_branch(duffing(), Sine(F, 0.5), args.pop("parameter"), args.pop("span"), **args)
    assert "\n" not in str(info.value)


def test_start_where_harmonic_balance_finds_no_orbit():
    # undamped and linear, forced at its natural frequency: no periodic orbit at the start
    with pytest.raises(OfrfError, match="found no orbit to continue from") as info:
        continue_branch(duffing(0.0, c=0.0), Sine(F, 1.0), "frequency", (1.0, 1.6), harmonics=3)
    assert "\n" not in str(info.value)


def test_cli_continue(monkeypatch, capsys, tmp_path):
    model = str(EXAMPLES / "duffing.toml")
    out = tmp_path / "duffing.nc"
    code, text, _ = run_cli(monkeypatch, capsys, "continue", model, "--param", "frequency=0.5:1.6", "--out",
                            str(out))
    assert code == 0 and out.exists() and text.count("fold") >= 2
    code, text, _ = run_cli(monkeypatch, capsys, "continue", model, "--param", "frequency=0.5:1.6", "--json")
    data = json.loads(text)
    assert [p["kind"] for p in data["special_points"]] == ["fold", "fold"]
    for bad in (["--param", "zz=0:1"], ["--param", "frequency=1:1"], ["--param", "frequency=0.5"],
                ["--param", "g=0:1@5"], ["--param", "frequency=0.5:1.6", "--max-step", "0"],
                ["--param", "frequency=0.5:1.6", "--out", str(tmp_path)]):
        code, _, err = run_cli(monkeypatch, capsys, "continue", model, *bad)
        assert code == 2 and err.startswith("error: ") and err.strip().count("\n") == 0


def test_neimark_sacker_of_the_forced_van_der_pol_oscillator():
    """x'' - 0.2 (1 - x²) x' + x = F sin(1.1 t): the entrained (period-one) orbit of the strongly forced
    oscillator loses stability as F decreases, a complex pair of Floquet multipliers leaving the unit circle
    (a torus is born: quasi-periodic response). The located point is checked by a hand-written DOP853
    variational integration: a complex pair of modulus 1, and det Φ = exp(∮ 0.2 (1 - x²) dt)."""
    mu, w = 0.2, 1.1
    vdp = PolynomialSystem(dofs=("x",), mass=1.0, damping=-mu, stiffness=1.0,
                           inputs=(Input("u", kind="force", forcing={"x": 1.0}),),
                           terms=(Term(mu, displacement={"x": 2}, velocity={"x": 1}),),
                           outputs=(Output("x", displacement={"x": 1}),))
    br = continue_branch(vdp, Sine(2.0, w), "amplitude", (0.01, 2.0), start=2.0, harmonics=9)
    ns = br.special("neimark-sacker")
    assert len(ns) == 1
    p = ns[0]
    assert np.all(np.abs(np.abs(p.multipliers) - 1) < 1e-4) and np.all(np.abs(p.multipliers.imag) > 0.1)
    assert br.stable[br.values > p.parameter + 0.01].all() and not br.stable[br.values < p.parameter - 0.01].any()
    start, end, Phi, trace = _one_period(
        p, w, lambda t, x, v, Fa: Fa * np.sin(w * t) + mu * (1 - x * x) * v - x,
        lambda x, v: np.array([[0.0, 1.0], [-1.0 - 2 * mu * x * v, mu * (1 - x * x)]]))
    assert np.all(np.abs(end - start) < 1e-7)
    m = np.linalg.eigvals(Phi)
    assert np.all(np.abs(np.abs(m) - 1) < 1e-4) and np.all(np.abs(m.imag) > 0.1)
    assert np.linalg.det(Phi) == pytest.approx(np.exp(trace), rel=1e-8)


def test_the_seven_dof_car_is_continued_like_a_one_dof_model():
    """The full car (7 dofs, nonlinear dampers, anti-roll bars) in frequency: the branch's points equal
    harmonic balance solved at the same frequencies and H from its own start."""
    from ofrf.vehicle import full_car

    car = full_car(damper="1000*v + 1882*v**2 + 1641*v**3", anti_roll=(20e3, 10e3))
    br = continue_branch(car, Sine(0.01, 5.0, input="zr_fl"), "frequency", (5.0, 30.0), harmonics=3,
                         outputs=["roll_acceleration"])
    assert br.values[-1] == 30.0 and br.end_status[1].value == "converged" and br.stable.all()
    for w in (10.0, 25.0):
        i = int(np.argmin(np.abs(br.values - w)))
        # (at the branch's own H = 3, whose neglected harmonics exceed the default truncation_tol)
        hb = steady_state(car, Sine(0.01, float(br.values[i]), input="zr_fl"), harmonics=3,
                          truncation_tol=float("inf"), outputs=["roll_acceleration"])
        assert hb.status[0].value == "converged"
        ref = hb.amplitude("roll_acceleration")[0]
        assert abs(br.amplitude("roll_acceleration")[i] - ref) < 1e-8 * ref
