"""Component step kinds: ``damper_fit`` (a polynomial law from a measured curve, several orders),
``realisability`` (is each design's damper law dissipative and monotone?) and ``realisability_map`` (where
in a plane of two parameters it is).

Damper laws are expressions of ``v`` (m/s), ``x`` (m) and the model's parameters (the force in N).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ...errors import ModelError, OfrfError
from ...status import Status
from ..base import CheckContext, Range, RunContext, StepOutcome, StepSpec, Writer, register
from ..laws import damper_law

__all__ = ["DamperFitStep", "RealisabilityMapStep", "RealisabilityStep"]

#: the digitised curve shipped with ofrf (Eberhard et al. 1999, the thesis's comfort damper)
SHIPPED_CURVE = "eberhard1999"


def _curve_path(data: str, base):
    from ...components.fitting import EBERHARD_CURVE

    return EBERHARD_CURVE if data == SHIPPED_CURVE else (base / data).resolve()


@register
class DamperFitStep(StepSpec):
    """Least-squares fits of a damper curve for several orders: coefficients, residual, inflections, shape
    verdict and window sensitivity. ``data`` is a CSV (velocity m/s, force N) relative to the study file, or
    ``"eberhard1999"`` for the shipped curve (``pixels = true``: its pixel columns with the thesis's
    transforms)."""

    kind: Literal["damper_fit"]
    data: str
    pixels: bool = False
    window: Range = [-0.51, 0.51]
    orders: list[int] = [2, 3, 4, 5]
    intercept: bool = False

    needs_excitation = False

    def check(self, ctx: CheckContext) -> None:
        if not self.orders or any(not 1 <= o <= 12 for o in self.orders):
            raise ModelError(f"orders: expected orders in [1, 12], got {self.orders}")
        if self.data != SHIPPED_CURVE and not _curve_path(self.data, ctx.base).is_file():
            raise ModelError(f"data: no such file '{self.data}' (relative to the study file)")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        from ...components.fitting import THESIS_CALIBRATION, compare_orders, read_curve

        v, f = read_curve(_curve_path(self.data, ctx.base), calibration=THESIS_CALIBRATION if self.pixels else None)
        rows = []
        for r in compare_orders(v, f, self.orders, window=tuple(self.window), intercept=self.intercept):
            rows.append({"order": r.order, "law": r.damper.text(), "coefficients": r.coefficients, "rms_N": r.rms,
                         "points": r.points, "inflections_m_s": "; ".join(f"{x:.3g}" for x in r.inflections),
                         "max_window_sensitivity": max(r.sensitivity) if r.sensitivity else 0.0,
                         "shape": "ok" if r.shape_ok else "; ".join(r.problems)})
        ctx.progress(1, 1)
        out.table("damper_fit", rows)
        good = [r["order"] for r in rows if r["shape"] == "ok"]
        msg = f"orders {self.orders}: shape ok for {good or 'none'}"
        return out.outcome(Status.CONVERGED, msg, {"rows": rows}, [])


@register
class RealisabilityStep(StepSpec):
    """Dissipativity and monotonicity of each design's damper law on a velocity range (m/s), with the worst
    points."""

    kind: Literal["realisability"]
    law: str
    range: Range = [-0.5, 0.5]
    designs: list[str]

    needs_excitation = False

    def check(self, ctx: CheckContext) -> None:
        ctx.check_designs(self.designs, "designs")
        damper_law(self.law, ctx.system.parameter_values, "law")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        from ...components import dissipative, monotone

        rows = []
        rng = (float(self.range[0]), float(self.range[1]))
        for name in self.designs:
            d = damper_law(self.law, {**ctx.system.parameter_values, **ctx.designs[name]}, "law")
            dis, mon = dissipative(d, rng), monotone(d, rng)
            rows.append({"design": name, "law": d.text(), "dissipative": dis.ok, "dissipative_detail": dis.detail,
                         "min_F_over_v": dis.margin, "monotone": mon.ok, "monotone_detail": mon.detail,
                         "min_dF_dv": mon.margin, "worst_slope_at_v": mon.worst[0]})
        ctx.progress(1, 1)
        out.table("realisability", rows)
        ok = [r["design"] for r in rows if r["dissipative"] and r["monotone"]]
        msg = f"dissipative and monotone on [{rng[0]:g}, {rng[1]:g}] m/s: {', '.join(ok) or 'none'}"
        return out.outcome(Status.CONVERGED, msg, {"rows": rows}, [])


@register
class RealisabilityMapStep(StepSpec):
    """Where in the plane of two parameters ``x``, ``y`` the law is dissipative / monotone on ``range``: a
    figure with the designs marked, and the point counts."""

    kind: Literal["realisability_map"]
    law: str
    range: Range = [-0.5, 0.5]
    x: str
    y: str
    x_range: Range
    y_range: Range
    points: int = 81
    designs: list[str] = []

    needs_excitation = False

    def check(self, ctx: CheckContext) -> None:
        ctx.check_names([self.x, self.y], "x, y")
        ctx.check_designs(self.designs, "designs")
        if not 2 <= self.points <= 401:
            raise ModelError(f"points: expected an integer in [2, 401], got {self.points}")
        damper_law(self.law, ctx.system.parameter_values, "law")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        from ...components import dissipative, monotone
        from ...report.figures import plot_categories

        xs = np.linspace(*self.x_range, self.points)
        ys = np.linspace(*self.y_range, self.points)
        rng = (float(self.range[0]), float(self.range[1]))
        base = ctx.system.parameter_values
        code = np.zeros((ys.size, xs.size), dtype=int)  # 0 both, 1 dissipative only, 2 monotone only, 3 neither
        try:
            for i, yv in enumerate(ys):
                for j, xv in enumerate(xs):
                    d = damper_law(self.law, {**base, self.x: xv, self.y: yv}, "law")
                    dis, mon = dissipative(d, rng).ok, monotone(d, rng).ok
                    code[i, j] = 0 if dis and mon else 1 if dis else 2 if mon else 3
        except OfrfError as e:
            raise ModelError(f"realisability_map: {e}") from None
        marks = {}
        for name in self.designs:
            p = ctx.designs[name]
            marks[name] = (p.get(self.x, base.get(self.x)), p.get(self.y, base.get(self.y)))
        out.figure(plot_categories(xs, ys, code, out.folder / "realisability_map.png",
                                   colors=["#8fd18f", "#f3d37a", "#9ecae1", "#e88080"], xlabel=self.x, ylabel=self.y,
                                   title=f"{self.law} on v in [{rng[0]:g}, {rng[1]:g}] m/s: green both, yellow "
                                         "dissipative only, red neither", marks=marks))
        counts = {"points": int(code.size), "dissipative_and_monotone": int((code == 0).sum()),
                  "dissipative_only": int((code == 1).sum()), "monotone_only": int((code == 2).sum()),
                  "neither": int((code == 3).sum())}
        out.table("realisability_map", [counts])
        ctx.progress(1, 1)
        msg = f"{counts['dissipative_and_monotone']} of {counts['points']} points dissipative and monotone"
        return out.outcome(Status.CONVERGED, msg, counts, [])
