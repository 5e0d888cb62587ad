"""The system: polynomial models, expressions, builders and model files."""

from .builders import quarter_car_1dof as quarter_car_1dof
from .builders import sdof_nondimensional as sdof_nondimensional
from .expr import Expr as Expr
from .expr import as_expr as as_expr
from .expr import parse_expression as parse_expression
from .numeric import NumericSystem as NumericSystem
from .system import Coordinate as Coordinate
from .system import Input as Input
from .system import Output as Output
from .system import Parameter as Parameter
from .system import PolynomialSystem as PolynomialSystem
from .system import Term as Term

__all__ = [
    "Expr",
    "as_expr",
    "parse_expression",
    "NumericSystem",
    "Coordinate",
    "Input",
    "Output",
    "Parameter",
    "PolynomialSystem",
    "Term",
    "quarter_car_1dof",
    "sdof_nondimensional",
]
