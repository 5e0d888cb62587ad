"""Builders for the thesis models (the method notes (docs/method.md), §1).

* :func:`sdof_nondimensional` — M1, the non-dimensional base-excited
  single-dof suspension with cubic damping/stiffness terms, in the
  ``(ξ1…ξ4)`` or the ``(a, b)`` form.
* :func:`quarter_car_1dof` — M2, the dimensional quarter car with a
  polynomial damper ``F_d = c v + a v² + b v³ (+ optional terms)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

from ..errors import ModelError
from .system import Input, Output, Parameter, PolynomialSystem, Term

__all__ = ["sdof_nondimensional", "quarter_car_1dof"]


def sdof_nondimensional(
    *,
    xi: float = 0.01,
    form: Literal["xi", "ab"] = "xi",
    xi1: float = 0.0,
    xi2: float = 0.0,
    xi3: float = 0.0,
    xi4: float = 0.0,
    a: float = 0.0,
    b: float = 0.0,
) -> PolynomialSystem:
    """M1: ``y'' + y + ξ y' + ξ1 y'^3 + ξ2 y'^2 y + ξ3 y' y^2 + ξ4 y^3 = u`` (non-dimensional time τ = ω0 t).

    Parameters
    ----------
    xi
        Linear damping ratio parameter ``ξ = c/sqrt(k m)``.
    form
        ``"xi"``: parameters ``xi1…xi4``. ``"ab"``: ``ξ1 = a, ξ2 = 3ab,
        ξ3 = 3ab², ξ4 = ab³`` so that the nonlinear force is ``a (y' + b y)^3``
        (parameters ``a``, ``b``).
    xi1, xi2, xi3, xi4
        Coefficients of ``y'^3, y'^2 y, y' y^2, y^3`` (``form="xi"``).
    a, b
        The ``(a, b)`` parameters (``form="ab"``).

    Returns
    -------
    PolynomialSystem
        dof ``y``; force input ``u`` (``u = Y sin(Ωτ)``); outputs
        ``transmitted_force`` (``F = y + ξ y' + nonlinear terms``),
        ``displacement``, ``velocity``, ``acceleration``.

    Examples
    --------
    >>> sdof_nondimensional(form="ab", a=3.89, b=-0.77).parameter_values
    {'xi': 0.01, 'a': 3.89, 'b': -0.77}
    """
    if form == "xi":
        if a != 0.0 or b != 0.0:
            raise ModelError("sdof_nondimensional: a and b belong to form='ab'")
        params = [Parameter("xi", xi, description="linear damping ξ")] + [
            Parameter(f"xi{i}", v, description=d)
            for i, v, d in (
                (1, xi1, "coefficient of y'^3 (damping-like)"),
                (2, xi2, "coefficient of y'^2 y (stiffness-like)"),
                (3, xi3, "coefficient of y' y^2 (damping-like)"),
                (4, xi4, "coefficient of y^3 (stiffness-like)"),
            )
        ]
        coefs = ("xi1", "xi2", "xi3", "xi4")
    elif form == "ab":
        if any(v != 0.0 for v in (xi1, xi2, xi3, xi4)):
            raise ModelError("sdof_nondimensional: xi1..xi4 belong to form='xi'")
        params = [
            Parameter("xi", xi, description="linear damping ξ"),
            Parameter("a", a, description="scale of the nonlinear force a (y' + b y)^3"),
            Parameter("b", b, description="displacement weight b in a (y' + b y)^3"),
        ]
        coefs = ("a", "3*a*b", "3*a*b**2", "a*b**3")
    else:
        raise ModelError(f"sdof_nondimensional: form must be 'xi' or 'ab', got {form!r}")
    terms = (
        Term(coefs[0], velocity={"y": 3}, name="damping_v3"),
        Term(coefs[1], velocity={"y": 2}, displacement={"y": 1}, name="stiffness_v2x"),
        Term(coefs[2], velocity={"y": 1}, displacement={"y": 2}, name="damping_vx2"),
        Term(coefs[3], displacement={"y": 3}, name="stiffness_x3"),
    )
    outputs = (
        Output("transmitted_force", displacement={"y": 1}, velocity={"y": "xi"}, terms={"*": 1},
               description="F = y + ξ y' + nonlinear terms (non-dimensional)"),
        Output("displacement", displacement={"y": 1}, description="relative displacement y"),
        Output("velocity", velocity={"y": 1}, description="relative velocity y'"),
        Output("acceleration", acceleration={"y": 1}, description="relative acceleration y''"),
    )
    return PolynomialSystem(
        dofs=("y",),
        mass=1.0,
        damping="xi",
        stiffness=1.0,
        inputs=(Input("u", kind="force", forcing={"y": 1.0}),),
        terms=terms,
        outputs=outputs,
        parameters=tuple(params),
        name=f"M1 non-dimensional SDOF ({form} form)",
        description="Thesis ch. 2: y'' + y + xi y' + xi1 y'^3 + xi2 y'^2 y + xi3 y' y^2 + xi4 y^3 = Y sin(Omega tau)",
    )


def quarter_car_1dof(
    *,
    mass: float = 290.0,
    stiffness: float = 16812.0,
    damping: float = 937.2,
    a: float = 0.0,
    b: float = 0.0,
    extra_terms: Mapping[str, tuple[int, int, float]] | None = None,
) -> PolynomialSystem:
    """M2: ``m x'' + k x + c x' + a x'^2 + b x'^3 (+ extra) = -m x_b''`` with ``x = x_2 - x_b``.

    Parameters
    ----------
    mass
        Sprung mass ``m``, kg.
    stiffness
        Spring stiffness ``k``, N/m.
    damping
        Linear damping ``c``, N·s/m.
    a, b
        Damper coefficients of ``v²`` (N·s²/m²) and ``v³`` (N·s³/m³).
    extra_terms
        Further damper terms, parameter name → ``(velocity power,
        displacement power, value)``; e.g. ``{"e": (2, 1, 100.0)}`` adds
        ``e x'^2 x``. The powers sum to at most :data:`~ofrf.model.expr.MAX_DEGREE`.

    Returns
    -------
    PolynomialSystem
        dof ``x`` (relative displacement, m); displacement input ``xb``
        (base displacement, m); outputs ``transmitted_force`` (N, ``k x + F_d``),
        ``damper_force`` (N), ``relative_displacement`` (m),
        ``relative_velocity`` (m/s), ``body_acceleration`` (m/s², absolute,
        ``x'' + x_b''``).

    Examples
    --------
    >>> qc = quarter_car_1dof(a=1882.0, b=1641.0)
    >>> [t.monomial_str() for t in qc.terms]
    ["x'^2", "x'^3"]
    """
    params = [
        Parameter("m", mass, unit="kg", description="sprung mass"),
        Parameter("k", stiffness, unit="N/m", description="spring stiffness"),
        Parameter("c", damping, unit="N*s/m", description="linear damping"),
        Parameter("a", a, unit="N*s^2/m^2", description="damper coefficient of v^2"),
        Parameter("b", b, unit="N*s^3/m^3", description="damper coefficient of v^3"),
    ]
    terms = [
        Term("a", velocity={"x": 2}, name="damper"),
        Term("b", velocity={"x": 3}, name="damper"),
    ]
    for name, spec in (extra_terms or {}).items():
        try:
            pv, pd, value = spec
        except (TypeError, ValueError):
            raise ModelError(
                f"extra_terms.{name}: expected (velocity power, displacement power, value), got {spec!r}"
            ) from None
        params.append(Parameter(name, value, description=f"damper coefficient of v^{pv} x^{pd}"))
        try:
            terms.append(Term(name, velocity={"x": pv}, displacement={"x": pd}, name="damper"))  # ≤ MAX_DEGREE
        except ModelError as exc:
            raise ModelError(f"extra_terms.{name}: {exc}") from None
    outputs = (
        Output("transmitted_force", displacement={"x": "k"}, velocity={"x": "c"}, terms={"damper": 1}, unit="N",
               description="force transmitted to the body, k x + F_d(x, x')"),
        Output("damper_force", velocity={"x": "c"}, terms={"damper": 1}, unit="N",
               description="damper force F_d(x, x')"),
        Output("relative_displacement", displacement={"x": 1}, unit="m", description="x = x2 - xb"),
        Output("relative_velocity", velocity={"x": 1}, unit="m/s", description="x'"),
        Output("body_acceleration", acceleration={"x": 1}, input_acceleration={"xb": 1}, unit="m/s^2",
               description="absolute body acceleration x2'' = x'' + xb''"),
    )
    return PolynomialSystem(
        dofs=("x",),
        mass="m",
        damping="c",
        stiffness="k",
        inputs=(Input("xb", kind="displacement", forcing_acceleration={"x": "-m"}, unit="m"),),
        terms=tuple(terms),
        outputs=outputs,
        parameters=tuple(params),
        name="M2 quarter car, 1 dof",
        description="Thesis ch. 3: m x'' + k x + c x' + a x'^2 + b x'^3 = -m xb'', xb = Yb sin(w t)",
    )
