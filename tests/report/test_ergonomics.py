"""Result objects: ``.plot()`` draws the result's own numbers, ``.to_xarray()`` holds them, notebook reprs."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from ofrf import BaseSine, Sine, quarter_car_1dof, sdof_nondimensional, steady_state  # noqa: E402


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def car():
    return quarter_car_1dof(a=1882.0, b=1641.0)


def test_steady_state(car):
    res = steady_state(car, BaseSine(0.05, 7.6), values={"b": np.array([0.0, 1641.0, 4000.0])})
    ax = res.plot("transmitted_force", periods=1.0)
    assert len(ax.lines) == 3 and "transmitted_force (N)" == ax.get_ylabel()
    t, y = res.time_history("transmitted_force", periods=1.0)
    np.testing.assert_allclose(ax.lines[1].get_ydata(), y[1])
    ds = res.to_xarray()
    np.testing.assert_allclose(2 * np.abs(ds["transmitted_force"].isel(harmonic=1).values),
                               res.amplitude("transmitted_force"))
    html = res._repr_html_()
    assert html.count("<tr>") == 4 and "converged" in html and "3 points" in html


def test_transmissibility_curve(car):
    from ofrf.solve.transmissibility import transmissibility

    w = np.geomspace(3, 30, 25)
    c = transmissibility(car, BaseSine(0.02, 7.6), w)
    ax = c.plot(label="eq. 3.7")
    np.testing.assert_allclose(ax.lines[0].get_ydata(), c.ratio)
    assert ax.get_legend().get_texts()[0].get_text() == "eq. 3.7"
    ds = c.to_xarray()
    np.testing.assert_allclose(ds["ratio"].values, c.ratio)
    assert list(ds["status"].values) == [s.value for s in c.status]
    assert "25 frequencies" in c._repr_html_()


def test_output_spectrum_and_gfrf(car):
    from ofrf.volterra import gfrf, output_spectrum

    spec = output_spectrum(car, BaseSine(0.002, 7.6), order=7)
    ds = spec.to_xarray()
    np.testing.assert_allclose(ds["transmitted_force"].values, spec.harmonics("transmitted_force"))
    np.testing.assert_allclose(ds["transmitted_force_by_order"].sum("order").values, ds["transmitted_force"].values)
    ax = spec.plot()
    fund = [ln for ln in ax.lines if ln.get_label() == "harmonic 1"][0]
    np.testing.assert_allclose(fund.get_ydata(), np.abs(spec.by_order()[0, :, 1])[np.abs(spec.by_order()[0, :, 1]) > 0])
    assert "converged" in spec._repr_html_()

    w = np.linspace(2, 20, 10)
    g = gfrf(car, w[:, None])  # H1 over frequency
    ax = g.plot()
    np.testing.assert_allclose(ax.lines[0].get_ydata(), np.abs(g.value))
    g3 = gfrf(car, [7.6, 7.6, -7.6], params=["a", "b"])
    ds = g3.to_xarray()
    assert list(ds["monomial"].values) == g3.monomials()
    np.testing.assert_allclose(ds["coefficient"].values[0], [c[0] for c in g3.polynomial.values()])
    assert "H3" in g3._repr_html_()


def test_ofrf_analytic_and_fitted():
    from ofrf.ofrf_fit import fit_ofrf
    from ofrf.volterra import analytic_ofrf

    m1 = sdof_nondimensional(form="ab", a=1.0, b=-0.5)
    o = analytic_ofrf(m1, Sine(0.02, 1.0), params=["a"], order=5)
    ax = o.plot("a", span=(0.0, 2.0), points=11)
    x = np.linspace(0, 2, 11)
    np.testing.assert_allclose(ax.lines[0].get_ydata(), o.amplitude(a=x))
    ds = o.to_xarray()
    assert ds.sizes["term"] == len(o.terms)
    np.testing.assert_allclose(ds["coefficient"].values, [complex(t.coefficient) for t in o.terms])
    assert "analytic" in o._repr_html_()
    fit = fit_ofrf(m1, Sine(0.2, 1.0), {"a": (0.5, 2.0)}, tol=0.01, seed=1)
    ax = fit.plot(points=21)
    xs = np.linspace(0.5, 2.0, 21)
    np.testing.assert_allclose(ax.lines[0].get_ydata(), fit.amplitude(a=xs))
    ds = fit.to_xarray()
    assert ds.attrs["source"] == "fit" and ds.sizes["term"] >= 2
    with pytest.raises(Exception, match="unknown parameter 'q'"):
        o.plot("q")


def test_design_result_and_run_result(tmp_path):
    from ofrf.design import optimize

    car = quarter_car_1dof(a=1882.0)
    best = optimize(car, BaseSine(0.05, 7.6), {"b": (0.0, 4000.0)}, starts=4)
    ds = best.to_xarray()
    assert float(ds["x"].sel(param="b")) == pytest.approx(best.x["b"])
    assert ds.attrs["status"] == best.status.value
    ax = best.plot(points=21)
    assert len(ax.lines) == 2 and ax.lines[1].get_ydata()[0] == pytest.approx(best.hb_amplitude)
    assert "DesignResult" in best._repr_html_()
