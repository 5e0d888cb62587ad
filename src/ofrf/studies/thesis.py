"""Published values of the thesis and the studies that recompute them.

Sources: the thesis's tables 2.1, 3.1, 3.2 and 3.4–3.7 (the verification
page of the documentation lists each with its tolerance and verdict). The published values came from a Simulink run evaluated with an FFT
window that is not an integer number of periods; they run 0.1–0.7 % above the
exact harmonic amplitude.
"""

from __future__ import annotations

from typing import Any

__all__ = ["DAMPERS", "TABLE_3", "TABLE_2_1", "chapter3_damper_table"]

#: Damper laws of thesis ch. 3, F_d = c v + a v² + b v³ (N, v in m/s).
DAMPERS: dict[str, dict[str, float]] = {
    "linear": {"c": 937.2, "a": 0.0, "b": 0.0},
    "fitted": {"c": 937.2, "a": 1882.0, "b": 1641.0},
    "OFRF-designed": {"c": 937.2, "a": 3800.0, "b": 4000.0},
}

#: Thesis tables 3.1, 3.2, 3.4–3.7: (Yb m, ω rad/s) → published transmitted-force amplitude (N) per damper.
TABLE_3: dict[str, dict[str, Any]] = {
    "3.1": {"Yb": 0.05, "omega": 7.6, "linear": 2159.9, "fitted": 1536.4, "OFRF-designed": 1278.0},
    "3.2": {"Yb": 0.05, "omega": 6.0, "linear": 1087.5, "fitted": 1056.4, "OFRF-designed": 1027.7},
    "3.4": {"Yb": 0.07, "omega": 7.6, "linear": 3023.8, "fitted": 1931.5, "OFRF-designed": 1611.7},
    "3.5": {"Yb": 0.10, "omega": 7.6, "linear": 4319.8, "fitted": 2468.6, "OFRF-designed": 2105.6},
    "3.6": {"Yb": 0.03, "omega": 7.6, "linear": 1295.9, "fitted": 1065.9, "OFRF-designed": 913.9},
    "3.7": {"Yb": 0.01, "omega": 7.6, "linear": 432.0, "fitted": 417.4, "OFRF-designed": 399.0},
}

#: Thesis table 2.1 (M1, Ω = 1, Y = 0.2): (ξ, a, b) → published amplitude of F.
TABLE_2_1: list[dict[str, float]] = [
    {"xi": 0.01, "a": 0.0, "b": 0.0, "amplitude": 20.0},
    {"xi": 0.25, "a": 0.0, "b": 0.0, "amplitude": 0.825},
    {"xi": 0.01, "a": 3.89, "b": -0.77, "amplitude": 0.251},
]


def chapter3_damper_table(table: str = "3.1") -> list[dict[str, Any]]:
    """Recompute one of the thesis's ch.-3 damper tables.

    For each damper: the transmitted-force fundamental amplitude by harmonic
    balance with the physical forcing ``m·Yb·ω²`` and with the thesis's
    ``m·Yb·ω0²``, the time-domain check (physical forcing), the published value
    and the relative differences.

    Parameters
    ----------
    table
        Key of :data:`TABLE_3`: ``"3.1"``, ``"3.2"``, ``"3.4"`` … ``"3.7"``.

    Returns
    -------
    list of dict
        One row per damper.
    """
    import numpy as np

    from ..excitation import BaseSine
    from ..model import quarter_car_1dof
    from ..solve import steady_state

    spec = TABLE_3[table]
    system = quarter_car_1dof()
    names = list(DAMPERS)
    values = {k: np.array([DAMPERS[n][k] for n in names]) for k in ("c", "a", "b")}
    out = "transmitted_force"
    phys = steady_state(system, BaseSine(spec["Yb"], spec["omega"]), values=values)
    thes = steady_state(system, BaseSine(spec["Yb"], spec["omega"], convention="thesis"), values=values)
    td = steady_state(system, BaseSine(spec["Yb"], spec["omega"]), values=values, method="time")
    rows = []
    for i, n in enumerate(names):
        d = DAMPERS[n]
        published = spec[n]
        a_p = float(phys.amplitude(out)[i])
        a_t = float(thes.amplitude(out)[i])
        law = f"{d['c']:g} v" + (f" + {d['a']:g} v² + {d['b']:g} v³" if d["a"] or d["b"] else "")
        rows.append({
            "table": table,
            "damper": n,
            "law": law,
            "Yb_m": spec["Yb"],
            "omega_rad_s": spec["omega"],
            "thesis": published,
            "physical": a_p,
            "diff_physical_pct": 100.0 * (published - a_p) / a_p,
            "thesis_convention": a_t,
            "diff_thesis_convention_pct": 100.0 * (published - a_t) / a_t,
            "time_domain": float(td.amplitude(out)[i]),
            "status": phys.status[i].value,
            "time_domain_status": td.status[i].value,
        })
    return rows
