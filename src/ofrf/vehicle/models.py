"""Vehicle ride models as :class:`~ofrf.model.PolynomialSystem`: 2-DOF quarter car, 4-DOF half car, 7-DOF car.

Every model is assembled from *corners*: a point of the body (weights of the body dofs giving its vertical
displacement), a suspension (spring ``ks``, damper ``cs`` plus any characteristic of
:mod:`ofrf.components` on the stroke), an unsprung mass and a tyre (``kt``, ``ct``) on a road input. The
suspension stroke of a corner is ``s = z_body_point − z_unsprung`` (m, positive in extension); the tyre is
linear and bilateral here (the time-domain contact with lift-off is a separate model).

Body coordinates: heave ``z`` (m, up), pitch ``theta`` (rad, nose up: a point ``x`` ahead of the centre of
gravity moves by ``x·θ``), roll ``phi`` (rad, left side up: a point ``y`` to the left moves by ``y·φ``).
Corners ``fl, fr, rl, rr``. Defaults are thesis table 4.2 (body 2010 kg, unsprung 29.2 kg, ks 129.8 kN/m,
cs 1000 N·s/m, kt 310 kN/m; inertias from the thesis's multibody model); the geometry the thesis does not
give has documented SUV-like defaults (:class:`VehicleGeometry`), every one overridable.

Examples
--------
>>> qc = quarter_car_2dof()
>>> qc.dofs, [i.name for i in qc.inputs]
(('zs', 'zu'), ['zr'])
>>> [round(f, 2) for f in modal_frequencies(qc)]   # body bounce and wheel hop, Hz
[2.14, 19.58]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ModelError

__all__ = ["VehicleGeometry", "quarter_car_2dof", "half_car", "full_car", "modal_frequencies", "CORNERS"]

CORNERS = ("fl", "fr", "rl", "rr")

BODY_MASS = 2010.0       # kg, thesis table 4.2
UNSPRUNG_MASS = 29.2     # kg per wheel
SPRING = 129.8e3         # N/m per corner
DAMPING = 1000.0         # N·s/m per corner
TYRE = 310e3             # N/m per wheel
IXX, IYY = 1060.0, 2280.0  # kg·m² (thesis: 1.06e9, 2.28e9 kg·mm²)


@dataclass(frozen=True)
class VehicleGeometry:
    """Geometry of the body and its suspension points (m). Not given by the thesis: SUV-like defaults.

    Parameters
    ----------
    wheelbase
        Front-to-rear axle distance ``L``, m (default 2.85).
    cg_to_front
        Centre of gravity to front axle ``a``, m (default 1.40; rear ``b = L − a``).
    track_front, track_rear
        Track widths, m (default 1.62 each).
    cg_height
        Centre-of-gravity height, m (default 0.70; used by handling models).
    """

    wheelbase: float = 2.85
    cg_to_front: float = 1.40
    track_front: float = 1.62
    track_rear: float = 1.62
    cg_height: float = 0.70

    def __post_init__(self) -> None:
        for f in ("wheelbase", "cg_to_front", "track_front", "track_rear", "cg_height"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v <= 0:
                raise ModelError(f"geometry.{f}: expected a positive length in m, got {v!r}")
        if not self.cg_to_front < self.wheelbase:
            raise ModelError(f"geometry: cg_to_front ({self.cg_to_front} m) must be less than the wheelbase "
                             f"({self.wheelbase} m)")

    @property
    def cg_to_rear(self) -> float:
        """``b = L − a``, m."""
        return self.wheelbase - self.cg_to_front

    def corner_position(self, corner: str) -> tuple[float, float]:
        """``(x, y)`` of a corner from the centre of gravity, m (x forward, y to the left).

        Parameters
        ----------
        corner
            One of ``fl, fr, rl, rr``.
        """
        x = self.cg_to_front if corner[0] == "f" else -self.cg_to_rear
        t = self.track_front if corner[0] == "f" else self.track_rear
        return x, (t / 2 if corner[1] == "l" else -t / 2)


class _Assembly:
    """Accumulates linear matrices as sums ``Σ weight · parameter`` per entry, then renders expressions."""

    def __init__(self, dofs: Sequence[str]) -> None:
        self.dofs = tuple(dofs)
        self.index = {d: i for i, d in enumerate(self.dofs)}
        n = len(self.dofs)
        self.M: list[list[dict[str, float]]] = [[{} for _ in range(n)] for _ in range(n)]
        self.C: list[list[dict[str, float]]] = [[{} for _ in range(n)] for _ in range(n)]
        self.K: list[list[dict[str, float]]] = [[{} for _ in range(n)] for _ in range(n)]

    @staticmethod
    def _add(entry: dict[str, float], param: str, w: float) -> None:
        entry[param] = entry.get(param, 0.0) + w

    def element(self, which: str, weights: Mapping[str, float], param: str) -> None:
        """Add ``param · g gᵀ`` for the coordinate ``g`` (dof → weight) to matrix ``which``."""
        mat = getattr(self, which)
        for a, wa in weights.items():
            for b, wb in weights.items():
                self._add(mat[self.index[a]][self.index[b]], param, wa * wb)

    @staticmethod
    def _expr(entry: dict[str, float]) -> Any:
        parts = [(p, w) for p, w in entry.items() if w != 0.0]
        if not parts:
            return 0.0
        return " + ".join(p if w == 1.0 else f"{w!r}*{p}" for p, w in parts).replace("+ -", "- ")

    def matrix(self, which: str) -> list[list[Any]]:
        """The matrix as nested lists of expressions."""
        return [[self._expr(e) for e in row] for row in getattr(self, which)]


def _damper_terms(damper: Any, coordinate: str, params: dict[str, Any], cs_name: str, suffix: str) -> list[Any]:
    """Model terms of a corner damper beyond its linear part (which goes in ``cs``); shared parameter names."""
    from ..components.damper import PolynomialDamper
    from ..model.system import Parameter, Term

    if damper is None:
        return []
    if isinstance(damper, str):
        damper = PolynomialDamper.parse(damper)
    if not isinstance(damper, PolynomialDamper):
        if not hasattr(damper, "terms") or not hasattr(damper, "dforce"):
            raise ModelError(f"damper: expected a law string, a PolynomialDamper or a characteristic of "
                             f"ofrf.components, got {type(damper).__name__}")
        c0 = float(damper.dforce(0.0))
        params[cs_name] = Parameter(cs_name, c0, unit="N*s/m", description="linear damping (slope at v = 0)")
        return list(damper.terms(coordinate, name=f"damper{suffix}", subtract_linear=c0))
    coefs = dict(damper.coefficients)
    if (0, 0) in coefs:
        raise ModelError("damper: the law has a constant force F(0, 0) ≠ 0")
    if (0, 1) in coefs:
        raise ModelError("damper: a linear x term is a spring; give it as the corner stiffness")
    params[cs_name] = Parameter(cs_name, coefs.pop((1, 0), 0.0), unit="N*s/m", description="linear damping")
    terms = []
    for (r, p), c in coefs.items():
        name = {(2, 0): "a", (3, 0): "b"}.get((r, p), f"e_{r}_{p}") + suffix
        if name not in params:
            params[name] = Parameter(name, c, description=f"damper coefficient of v^{r} x^{p}")
        terms.append(Term(name, velocity={coordinate: r} if r else None, displacement={coordinate: p} if p else None,
                          acts_on=coordinate, name=f"damper{suffix}"))
    return terms


def _build(name: str, description: str, body: Sequence[tuple[str, float, str, str]],
           corners: Sequence[tuple[str, dict[str, float], str]], *, unsprung_mass: float,
           springs: Mapping[str, float], dampers: Mapping[str, Any], damping: Mapping[str, float],
           tyre_stiffness: float, tyre_damping: float, anti_roll: Sequence[tuple[str, str, str, float]] = (),
           single: bool = False) -> Any:
    """A ride model from its body dofs ``(dof, value, unit, description)`` and corners ``(corner, body-point
    weights, axle suffix)``; ``single``: one corner, names without a corner suffix (the quarter car)."""
    from ..model.system import Coordinate, Input, PolynomialSystem

    for what, v in (("unsprung_mass", unsprung_mass), ("tyre_stiffness", tyre_stiffness)):
        if not v > 0:
            raise ModelError(f"{what}: expected a positive number, got {v}")
    if tyre_damping < 0:
        raise ModelError(f"tyre_damping: expected ≥ 0, got {tyre_damping}")
    dofs = [d for d, _, _, _ in body] + [f"zu{'' if single else '_' + c}" for c, _, _ in corners]
    asm = _Assembly(dofs)
    params = _body_and_wheel_parameters(asm, body, unsprung_mass=unsprung_mass, springs=springs,
                                        tyre_stiffness=tyre_stiffness, tyre_damping=tyre_damping)
    coords, inputs, terms, outputs = [], [], [], []
    strokes: dict[str, dict[str, float]] = {}
    for c, weights, axle in corners:
        sfx = "" if single else f"_{c}"
        zu = f"zu{sfx}"
        stroke = f"stroke{sfx}"
        g = {**weights, zu: -1.0}
        strokes[c] = g
        coords.append(Coordinate(stroke, g))
        asm.element("M", {zu: 1.0}, "mu")
        asm.element("K", g, f"ks{axle}")
        asm.element("K", {zu: 1.0}, "kt")
        cs_name = _axle_damper(params, axle, dampers=dampers, damping=damping, single=single)
        corner_terms = [_retarget(t, stroke, f"damper{sfx}") for t in params[f"_terms{axle}"]]
        terms += corner_terms
        asm.element("C", g, cs_name)
        if tyre_damping:
            asm.element("C", {zu: 1.0}, "ct")
        zr = f"zr{sfx}"
        inputs.append(Input(zr, kind="displacement", forcing={zu: "kt"},
                            forcing_rate={zu: "ct"} if tyre_damping else None, unit="m"))
        outputs += _corner_outputs(sfx, g, weights, axle=axle, cs_name=cs_name,
                                   damper_terms={t.name for t in corner_terms}, tyre_damping=tyre_damping,
                                   single=single)
    _anti_roll_bars(asm, params, anti_roll, strokes)
    if not single:
        outputs += _body_outputs(dofs)
    plist = tuple(v for k, v in params.items() if not k.startswith("_"))
    return PolynomialSystem(dofs=tuple(dofs), mass=asm.matrix("M"), damping=asm.matrix("C"),
                            stiffness=asm.matrix("K"), coordinates=tuple(coords), inputs=tuple(inputs),
                            terms=tuple(terms), outputs=tuple(outputs), parameters=plist, name=name,
                            description=description)


def _body_and_wheel_parameters(asm: _Assembly, body: Sequence[tuple[str, float, str, str]], *,
                               unsprung_mass: float, springs: Mapping[str, float], tyre_stiffness: float,
                               tyre_damping: float) -> dict[str, Any]:
    """The parameters of the body inertias (entered in ``asm``'s mass matrix), the wheel, the tyre and the
    springs per axle, by name."""
    from ..model.system import Parameter

    params: dict[str, Any] = {}
    for dof, value, unit, desc in body:
        pname = {"zs": "ms", "z": "ms", "theta": "iyy", "phi": "ixx"}[dof]
        params[pname] = Parameter(pname, value, unit=unit, description=desc)
        asm.element("M", {dof: 1.0}, pname)
    params["mu"] = Parameter("mu", unsprung_mass, unit="kg", description="unsprung mass per wheel")
    params["kt"] = Parameter("kt", tyre_stiffness, unit="N/m", description="tyre vertical stiffness")
    if tyre_damping:
        params["ct"] = Parameter("ct", tyre_damping, unit="N*s/m", description="tyre vertical damping")
    for axle, k in springs.items():
        params[f"ks{axle}"] = Parameter(f"ks{axle}", k, unit="N/m", description=f"suspension stiffness {axle}")
    return params


def _axle_damper(params: dict[str, Any], axle: str, *, dampers: Mapping[str, Any], damping: Mapping[str, float],
                 single: bool) -> str:
    """The name of the axle's linear damping parameter; the first corner of an axle adds it and the damper's
    terms (on the placeholder coordinate ``@``, kept as ``params["_terms<axle>"]``) to ``params``."""
    from ..model.system import Parameter

    cs_name = f"cs{axle}"
    if cs_name not in params:
        law = dampers.get(axle)
        shared = dampers.get("_f") is dampers.get("_r")  # one law on every corner: one set of parameters
        terms_axle = _damper_terms(law, "@", params, cs_name, "" if single or shared else axle)
        if cs_name not in params:
            params[cs_name] = Parameter(cs_name, damping[axle], unit="N*s/m", description=f"damping {axle}")
        params.setdefault(f"_terms{axle}", terms_axle)
    return cs_name


def _corner_outputs(sfx: str, g: Mapping[str, float], weights: Mapping[str, float], *, axle: str, cs_name: str,
                    damper_terms: set[str], tyre_damping: float, single: bool) -> list[Any]:
    """A corner's outputs: stroke (``g``: its dof weights), suspension force, tyre force and the body
    acceleration at the corner (``weights``: the body point's dof weights)."""
    from ..model.system import Output

    zu, zr = f"zu{sfx}", f"zr{sfx}"
    return [
        Output(f"stroke{sfx}", displacement=g, unit="m", description="suspension stroke (extension > 0)"),
        Output(f"suspension_force{sfx}", displacement={k: f"{w!r}*ks{axle}" for k, w in g.items()},
               velocity={k: f"{w!r}*{cs_name}" for k, w in g.items()}, terms={n: 1 for n in damper_terms} or None,
               unit="N", description="spring + damper force on the body"),
        Output(f"tyre_force{sfx}", displacement={zu: "-kt"}, velocity={zu: "-ct"} if tyre_damping else None,
               input={zr: "kt"}, input_rate={zr: "ct"} if tyre_damping else None, unit="N",
               description="dynamic tyre force (static load not included; contact lost below −static)"),
        Output(f"body_acceleration{sfx}" if not single else "body_acceleration", acceleration=dict(weights),
               unit="m/s^2", description="vertical acceleration of the body at the corner"),
    ]


def _anti_roll_bars(asm: _Assembly, params: dict[str, Any], anti_roll: Sequence[tuple[str, str, str, float]],
                    strokes: Mapping[str, Mapping[str, float]]) -> None:
    """Add each bar ``(left corner, right corner, parameter, rate)`` on the stroke difference to ``asm``'s
    stiffness and its rate parameter to ``params``."""
    from ..model.system import Parameter

    for left, right, pname, k in anti_roll:
        params[pname] = Parameter(pname, k, unit="N/m", description="anti-roll bar rate at the wheel")
        h: dict[str, float] = dict(strokes[left])
        for d, w in strokes[right].items():
            h[d] = h.get(d, 0.0) - w
        asm.element("K", {d: w for d, w in h.items() if w}, pname)


def _body_outputs(dofs: Sequence[str]) -> list[Any]:
    """The body's heave (at the centre of gravity), pitch and roll accelerations, where it has those dofs."""
    from ..model.system import Output

    outputs = [Output("body_acceleration", acceleration={dofs[0]: 1.0}, unit="m/s^2",
                      description="heave acceleration at the centre of gravity")]
    if "theta" in dofs:
        outputs.append(Output("pitch_acceleration", acceleration={"theta": 1.0}, unit="rad/s^2"))
    if "phi" in dofs:
        outputs.append(Output("roll_acceleration", acceleration={"phi": 1.0}, unit="rad/s^2"))
    return outputs


def _retarget(term: Any, coordinate: str, name: str) -> Any:
    """A damper term written on the placeholder coordinate ``@``, moved to ``coordinate`` and named ``name``."""
    import dataclasses

    def move(m: Any) -> Any:
        return None if not m else {coordinate if k == "@" else k: v for k, v in dict(m).items()}

    window = term.window
    if window is not None:
        window = (coordinate, *window[1:])
    return dataclasses.replace(term, displacement=move(term.displacement), velocity=move(term.velocity),
                               acts_on=coordinate, window=window, name=name)


def quarter_car_2dof(*, sprung_mass: float = BODY_MASS / 4, unsprung_mass: float = UNSPRUNG_MASS,
                     stiffness: float = SPRING, damping: float = DAMPING, tyre_stiffness: float = TYRE,
                     tyre_damping: float = 0.0, damper: Any = None) -> Any:
    """Quarter car: sprung mass on a suspension over an unsprung mass on a tyre, driven by the road.

    Parameters
    ----------
    sprung_mass
        kg (default a quarter of the thesis's 2010 kg body).
    unsprung_mass
        kg (default 29.2).
    stiffness
        Suspension stiffness, N/m (default 129.8e3).
    damping
        Linear suspension damping, N·s/m (default 1000); replaced by the linear part of ``damper``.
    tyre_stiffness, tyre_damping
        Tyre vertical stiffness (N/m, default 310e3) and damping (N·s/m, default 0; the thesis's .tir
        file has 3100).
    damper
        Optional damper characteristic on the stroke velocity: a law string in ``v`` and ``x``
        (``"1000*v + 1882*v**2 + 1641*v**3"``), a :class:`~ofrf.components.PolynomialDamper` (its ``v²``,
        ``v³`` coefficients become parameters ``a``, ``b``; others ``e_<r>_<p>``) or any characteristic of
        :mod:`ofrf.components` (entered exactly as windowed terms).

    Returns
    -------
    PolynomialSystem
        dofs ``zs`` (body) and ``zu`` (wheel), m; input ``zr`` (road displacement, m); coordinate
        ``stroke``; outputs ``stroke`` (m), ``suspension_force``, ``tyre_force`` (N, dynamic) and
        ``body_acceleration`` (m/s²).
    """
    if not sprung_mass > 0:
        raise ModelError(f"sprung_mass: expected a positive number, got {sprung_mass}")
    return _build("quarter car, 2 dof", "Sprung mass on a suspension over an unsprung mass on a tyre",
                  [("zs", sprung_mass, "kg", "sprung mass")], [("", {"zs": 1.0}, "")], unsprung_mass=unsprung_mass,
                  springs={"": stiffness}, dampers={"": damper}, damping={"": damping},
                  tyre_stiffness=tyre_stiffness, tyre_damping=tyre_damping, single=True)


def half_car(*, geometry: VehicleGeometry | None = None, body_mass: float = BODY_MASS / 2,
             pitch_inertia: float = IYY / 2, unsprung_mass: float = UNSPRUNG_MASS,
             stiffness: float | tuple[float, float] = SPRING, damping: float | tuple[float, float] = DAMPING,
             tyre_stiffness: float = TYRE, tyre_damping: float = 0.0, damper: Any = None,
             damper_rear: Any = None) -> Any:
    """Half car (pitch plane): body heave and pitch on front and rear suspensions, two wheels.

    Parameters
    ----------
    geometry
        Wheelbase and centre-of-gravity position (:class:`VehicleGeometry`; default SUV-like).
    body_mass
        kg (default half of the thesis's 2010 kg).
    pitch_inertia
        kg·m² (default half of the thesis's Iyy = 2280 kg·m²).
    unsprung_mass
        kg per wheel.
    stiffness, damping
        Per corner, N/m and N·s/m; a number for both axles or ``(front, rear)``.
    tyre_stiffness, tyre_damping
        N/m, N·s/m.
    damper, damper_rear
        Damper characteristics (as in :func:`quarter_car_2dof`); ``damper`` acts on both axles unless
        ``damper_rear`` is given.

    Returns
    -------
    PolynomialSystem
        dofs ``z, theta, zu_f, zu_r``; inputs ``zr_f``, ``zr_r`` (the rear one is the front one delayed by
        ``wheelbase / speed`` on a road); outputs per corner (``stroke_f`` …) and ``body_acceleration``,
        ``pitch_acceleration``.
    """
    g = geometry or VehicleGeometry()
    ks, cs = _pair(stiffness, "stiffness"), _pair(damping, "damping")
    corners = [("f", {"z": 1.0, "theta": g.cg_to_front}, "_f"), ("r", {"z": 1.0, "theta": -g.cg_to_rear}, "_r")]
    return _build("half car, 4 dof", "Body heave and pitch on front and rear suspensions",
                  [("z", body_mass, "kg", "body mass"), ("theta", pitch_inertia, "kg*m^2", "pitch inertia")],
                  corners, unsprung_mass=unsprung_mass, springs={"_f": ks[0], "_r": ks[1]},
                  dampers=_dampers(damper, damper_rear), damping={"_f": cs[0], "_r": cs[1]},
                  tyre_stiffness=tyre_stiffness, tyre_damping=tyre_damping)


def full_car(*, geometry: VehicleGeometry | None = None, body_mass: float = BODY_MASS, pitch_inertia: float = IYY,
             roll_inertia: float = IXX, unsprung_mass: float = UNSPRUNG_MASS,
             stiffness: float | tuple[float, float] = SPRING, damping: float | tuple[float, float] = DAMPING,
             tyre_stiffness: float = TYRE, tyre_damping: float = 0.0, anti_roll: tuple[float, float] = (0.0, 0.0),
             damper: Any = None, damper_rear: Any = None) -> Any:
    """Seven-dof ride model: body heave, pitch and roll on four suspensions, four wheels (thesis M3).

    Parameters
    ----------
    geometry
        :class:`VehicleGeometry` (default SUV-like).
    body_mass
        kg (default 2010).
    pitch_inertia, roll_inertia
        Iyy and Ixx, kg·m² (defaults 2280 and 1060).
    unsprung_mass
        kg per wheel (default 29.2).
    stiffness, damping
        Per corner, N/m and N·s/m; one number or ``(front, rear)``.
    tyre_stiffness, tyre_damping
        N/m, N·s/m.
    anti_roll
        Anti-roll bar rates ``(front, rear)`` at the wheel, N/m (a bar adds ``k (s_left − s_right)`` to
        the left corner and the opposite to the right one); 0 = none.
    damper, damper_rear
        Damper characteristics (as in :func:`quarter_car_2dof`); ``damper`` acts on all four corners
        unless ``damper_rear`` is given.

    Returns
    -------
    PolynomialSystem
        dofs ``z, theta, phi, zu_fl, zu_fr, zu_rl, zu_rr``; inputs ``zr_fl … zr_rr``; outputs per corner
        (``stroke_fl``, ``suspension_force_fl``, ``tyre_force_fl``, ``body_acceleration_fl`` …) and
        ``body_acceleration`` (heave at the centre of gravity), ``pitch_acceleration``,
        ``roll_acceleration``.
    """
    g = geometry or VehicleGeometry()
    ks, cs = _pair(stiffness, "stiffness"), _pair(damping, "damping")
    arb = _pair(anti_roll, "anti_roll", allow_zero=True)
    corners = []
    for c in CORNERS:
        x, y = g.corner_position(c)
        corners.append((c, {"z": 1.0, "theta": x, "phi": y}, "_f" if c[0] == "f" else "_r"))
    bars = [(left, right, f"karb_{axle}", k) for (left, right, axle), k in
            zip((("fl", "fr", "f"), ("rl", "rr", "r")), arb) if k]
    return _build("full car, 7 dof", "Body heave, pitch and roll on four suspensions (thesis M3)",
                  [("z", body_mass, "kg", "body mass"), ("theta", pitch_inertia, "kg*m^2", "pitch inertia Iyy"),
                   ("phi", roll_inertia, "kg*m^2", "roll inertia Ixx")],
                  corners, unsprung_mass=unsprung_mass, springs={"_f": ks[0], "_r": ks[1]},
                  dampers=_dampers(damper, damper_rear), damping={"_f": cs[0], "_r": cs[1]},
                  tyre_stiffness=tyre_stiffness, tyre_damping=tyre_damping, anti_roll=bars)


def _pair(v: Any, what: str, *, allow_zero: bool = False) -> tuple[float, float]:
    pair = (v, v) if isinstance(v, int | float) and not isinstance(v, bool) else tuple(v)
    if len(pair) != 2:
        raise ModelError(f"{what}: expected a number or (front, rear), got {v!r}")
    out = (float(pair[0]), float(pair[1]))
    if any(not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero) for x in out):
        raise ModelError(f"{what}: expected {'non-negative' if allow_zero else 'positive'} numbers, got {v!r}")
    return out


def _dampers(front: Any, rear: Any) -> dict[str, Any]:
    return {"_f": front, "_r": front if rear is None else rear}


def modal_frequencies(system: Any, values: Mapping[str, float] | None = None) -> list[float]:
    """Undamped natural frequencies of the linear part, Hz, ascending.

    :meth:`~ofrf.model.PolynomialSystem.natural_frequencies` (rad/s) in Hz.

    Parameters
    ----------
    system
        Any :class:`~ofrf.model.PolynomialSystem`.
    values
        Parameter overrides.
    """
    sysv = system.with_values(**values) if values else system
    return [float(w / (2 * np.pi)) for w in sysv.natural_frequencies()]
