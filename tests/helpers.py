"""Test models not (yet) provided by the library's builders."""

from __future__ import annotations


def two_dof_system():
    """Body on a nonlinear suspension over a wheel on a tyre (2 dofs, relative coordinate, even and odd terms)."""
    from ofrf.model import Coordinate, Input, Output, Parameter, PolynomialSystem, Term

    return PolynomialSystem(
        dofs=("zs", "zu"),
        mass=[["ms", 0], [0, "mu"]],
        damping=[["cs", "-cs"], ["-cs", "cs"]],
        stiffness=[["ks", "-ks"], ["-ks", "ks + kt"]],
        coordinates=(Coordinate("stroke", {"zs": 1, "zu": -1}),),
        inputs=(Input("zr", kind="displacement", forcing={"zu": "kt"}),),
        terms=(
            Term("a", velocity={"stroke": 2}, name="damper"),
            Term("b", velocity={"stroke": 3}, name="damper"),
            Term("k3", displacement={"stroke": 3}, name="spring"),
        ),
        outputs=(
            Output("body_acceleration", acceleration={"zs": 1}, unit="m/s^2"),
            Output("stroke", displacement={"zs": 1, "zu": -1}, unit="m"),
            Output("tyre_force", displacement={"zu": "-kt"}, input={"zr": "kt"}, unit="N"),
            Output("suspension_force", displacement={"zs": "ks", "zu": "-ks"}, velocity={"zs": "cs", "zu": "-cs"},
                   terms={"damper": 1, "spring": 1}, unit="N"),
        ),
        parameters=(
            Parameter("ms", 290.0), Parameter("mu", 40.0), Parameter("ks", 16812.0), Parameter("cs", 900.0),
            Parameter("kt", 190000.0), Parameter("a", 800.0), Parameter("b", 1500.0), Parameter("k3", 2.0e6),
        ),
        name="2-dof quarter car",
    )
