"""Numeric arrays of a :class:`~ofrf.model.system.PolynomialSystem` for a batch of parameter points.

The solvers work on these arrays; every expression of the model is evaluated
once per batch with numpy. Shapes (``B`` batch points, ``n`` dofs, ``m``
inputs, ``nc`` coordinates, ``nt`` terms, ``no`` outputs):

=================  ======================  ==========================================
name               shape                   meaning
=================  ======================  ==========================================
``M, C, K``        ``(B, n, n)``           mass, damping, stiffness
``forcing``        ``(B, 3, n, m)``        generalised force per unit u, u̇, ü
``W``              ``(B, nc, n)``          coordinate weights (dofs first)
``coef``           ``(B, nt)``             term coefficients
``acts``           ``(B, nt, n)``          generalised-force direction of each term
``pd, pv``         ``(nt, nc)``            displacement / velocity powers (int64)
``win``            ``(nt, 4)``             window of each term: coordinate index (-1: none),
                                           kind (0 displacement, 1 velocity), lo, hi
``out_q`` etc.     ``(B', no, n)``         output weights on q, q̇, q̈
``out_u``          ``(B', no, 3, m)``      output weights on u, u̇, ü
``out_terms``      ``(B', no, nt)``        output weights on the terms
=================  ======================  ==========================================

The output weights have ``B' = 1`` (one row, shared by every point) where no
output expression uses a parameter that varies across the batch, else
``B' = B``; they broadcast against ``(B, ...)`` arrays either way.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from .._arrays import as_batch_array
from ..errors import ExpressionError, ModelError

if TYPE_CHECKING:  # pragma: no cover
    from .expr import Expr

#: a :class:`~ofrf.model.system.PolynomialSystem` (by its attributes: ``system`` imports this module, so this
#: one does not import ``system``, not even for annotations)
PolynomialSystem = Any

__all__ = ["NumericSystem", "batch_values", "check_mass_matrix", "dynamic_stiffness"]


def dynamic_stiffness(K: np.ndarray, M: np.ndarray, C: np.ndarray, w: Any) -> np.ndarray:
    """The dynamic stiffness ``K − ω² M + jω C`` of the linear part (complex).

    Plain numpy broadcasting: ``w`` carries the axes of the frequencies and the matrices those of the
    points, e.g. ``w`` of shape ``(B, 1, 1)`` with matrices ``(B, n, n)`` (one frequency per point), or
    ``(F, B, 1, 1)`` with ``(1, B, n, n)`` (``F`` frequencies for every point).

    Parameters
    ----------
    K, M, C
        Stiffness (N/m), mass (kg) and damping (N·s/m) matrices for translational dofs, shape ``(..., n, n)``.
    w
        Angular frequencies, rad/s: a scalar or an array broadcasting against the matrices (trailing axes
        of length 1 for ``n, n``).

    Returns
    -------
    numpy.ndarray
        Complex, the broadcast shape of ``w`` and the matrices, ``(..., n, n)``.

    Examples
    --------
    >>> import numpy as np
    >>> one = np.ones((1, 1, 1))
    >>> dynamic_stiffness(4.0 * one, one, 0.5 * one, np.array([2.0])[:, None, None])[:, 0, 0]
    array([0.+1.j])
    """
    return K - w**2 * M + 1j * w * C


def check_mass_matrix(m: np.ndarray, dofs: Sequence[str]) -> None:
    """Raise :class:`ModelError` unless every ``m[b]`` is symmetric positive definite.

    Parameters
    ----------
    m
        Mass matrices, shape ``(B, n, n)``.
    dofs
        Dof names, for the message.

    Raises
    ------
    ModelError
        A mass that is not positive (one dof), or a mass matrix that is not symmetric positive definite.
    """
    n = m.shape[-1]
    if n == 1:
        bad = np.flatnonzero(~(m[:, 0, 0] > 0))
        if bad.size:
            raise ModelError(f"mass of dof {dofs[0]} must be positive, got {m[bad[0], 0, 0]:g}")
        return
    if not np.allclose(m, np.swapaxes(m, -1, -2), rtol=1e-12, atol=0):
        raise ModelError("mass matrix must be symmetric")
    eig = np.linalg.eigvalsh(m)
    bad = np.flatnonzero(~(eig[:, 0] > 0))
    if bad.size:
        raise ModelError(f"mass matrix must be positive definite (smallest eigenvalue {eig[bad[0], 0]:g})")


def batch_values(system: PolynomialSystem, values: Mapping[str, Any] | None) -> tuple[dict[str, np.ndarray], int]:
    """Merge batch overrides with the system's current values.

    Parameters
    ----------
    system
        The model; parameters not in ``values`` keep their current values.
    values
        Parameter name → scalar or 1-D array of shape ``(B,)``; ``None`` for none.

    Returns
    -------
    values : dict
        Parameter name → array of shape ``(B,)``.
    size : int
        Batch size ``B`` (1 when every value is a scalar).

    Raises
    ------
    ModelError
        Unknown names, non-numeric or non-finite values, arrays of different
        lengths or more than one dimension.
    """
    values = dict(values or {})
    system.check_parameter_names(values)
    arrays: dict[str, np.ndarray] = {}
    size = 1
    for name, v in values.items():
        a = as_batch_array(v, f"parameter {name}", ModelError)
        if a.size != 1:
            if size not in (1, a.size):
                raise ModelError(f"parameter {name}: {a.size} values where other parameters have {size}")
            size = a.size
        arrays[name] = a
    out = {}
    for p in system.parameters:
        a = arrays.get(p.name)
        out[p.name] = np.full(size, float(p.value if a is None else a[0])) if a is None or a.size == 1 \
            else np.array(a, dtype=float)
    return out, size


@dataclass(frozen=True)
class NumericSystem:
    """Evaluated model arrays for ``size`` parameter points (see module docstring)."""

    system: PolynomialSystem
    values: dict[str, np.ndarray]
    size: int
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    forcing: np.ndarray
    W: np.ndarray
    coef: np.ndarray
    acts: np.ndarray
    pd: np.ndarray
    pv: np.ndarray
    win: np.ndarray
    out_q: np.ndarray
    out_dq: np.ndarray
    out_ddq: np.ndarray
    out_u: np.ndarray
    out_terms: np.ndarray

    @classmethod
    def build(cls, system: PolynomialSystem, values: Mapping[str, Any] | None = None) -> NumericSystem:
        """Evaluate every expression of ``system`` for a batch of parameter points.

        Parameters
        ----------
        system
            The model.
        values
            Parameter name → scalar or 1-D array of shape ``(B,)`` (see :func:`batch_values`); parameters
            left out keep their current values.

        Returns
        -------
        NumericSystem
            The arrays of the module docstring for ``B`` points.

        Raises
        ------
        ModelError
            For invalid parameter values or an expression that cannot be evaluated.
        """
        vals, B = batch_values(system, values)
        M = _matrix(system.mass, "mass", vals, B, system.n_dofs)
        check_mass_matrix(M, system.dofs)
        C = _matrix(system.damping, "damping", vals, B, system.n_dofs)
        K = _matrix(system.stiffness, "stiffness", vals, B, system.n_dofs)
        forcing = _forcing(system, vals, B)
        W = _coordinate_weights(system, vals, B)
        coef, acts, pd, pv, win = _term_arrays(system, vals, B)
        # the output weights: one row for all points where none of their expressions varies across the batch
        given = values or {}  # (parameters left out are the same for every point)
        Bo = B if any(p in given and vals[p].size > 1 and np.any(vals[p] != vals[p][0])
                      for p in system.output_parameters) else 1
        vals_o = vals if Bo == B else {name: a[:1] for name, a in vals.items()}
        return cls(
            system=system,
            values=vals,
            size=B,
            M=M,
            C=C,
            K=K,
            forcing=forcing,
            W=W,
            coef=coef,
            acts=acts,
            pd=pd,
            pv=pv,
            win=win,
            **_output_weights(system, vals_o, Bo),
        )

    @property
    def n(self) -> int:
        """Number of dofs."""
        return self.M.shape[-1]

    @cached_property
    def Minv(self) -> np.ndarray:
        """Inverse mass matrices, shape ``(B, n, n)`` (computed once)."""
        if self.n == 1:
            return 1.0 / self.M
        return np.linalg.inv(self.M)

    @property
    def max_degree(self) -> int:
        """Largest total degree of the terms (1 when linear)."""
        if self.pd.shape[0] == 0:
            return 1
        degree = int((self.pd + self.pv).sum(axis=1).max())
        if np.any(self.win[:, 0] >= 0):
            # piecewise terms are not band-limited: sample as if of degree 15 (16 samples per harmonic)
            degree = max(degree, 15)
        return degree

    def take(self, index: np.ndarray) -> NumericSystem:
        """The sub-batch at ``index`` (integer array).

        Parameters
        ----------
        index
            Integer indices into the batch axis ``B``, shape ``(B',)``.
        """
        idx = np.asarray(index)
        kw = {}
        for f in ("M", "C", "K", "forcing", "W", "coef", "acts"):
            kw[f] = getattr(self, f)[idx]
        for f in ("out_q", "out_dq", "out_ddq", "out_u", "out_terms"):
            a = getattr(self, f)
            kw[f] = a if a.shape[0] == 1 else a[idx]
        return NumericSystem(
            system=self.system,
            values={k: v[idx] for k, v in self.values.items()},
            size=int(idx.size),
            pd=self.pd,
            pv=self.pv,
            win=self.win,
            **kw,
        )

    def with_coefficients(self, coef: np.ndarray) -> NumericSystem:
        """The same batch with other term coefficients, shape ``(B, nt)``.

        Parameters
        ----------
        coef
            New term coefficients, shape ``(B, nt)`` (units of each term's force per unit monomial).
        """
        return replace(self, coef=np.asarray(coef, dtype=float))

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies (rad/s) of the linear part, shape ``(B, n)``, ascending."""
        lam = np.linalg.eigvals(np.linalg.solve(self.M, self.K))
        lam = np.sort(np.real(lam), axis=-1)
        return np.sqrt(np.clip(lam, 0.0, None))


def _evaluate(e: Expr, where: str, values: Mapping[str, np.ndarray], size: int) -> np.ndarray:
    """``e`` at the batch ``values`` (parameter → ``(size,)``): a scalar or one value per point.

    Raises
    ------
    ModelError
        The expression cannot be evaluated (the message names ``where``).
    """
    try:
        r = e.evaluate(values)
    except ExpressionError as exc:
        raise ModelError(f"{where}: {exc}") from None
    # (a scalar or one value per point: both broadcast where they are stored)
    return r if r.ndim == 0 or r.shape == (size,) else np.broadcast_to(r, (size,))


def _matrix(rows: Any, where: str, values: Mapping[str, np.ndarray], B: int, n: int) -> np.ndarray:
    """A linear matrix (``n × n`` expressions) for ``B`` points, shape ``(B, n, n)``."""
    out = np.empty((B, n, n))
    for i, row in enumerate(rows):
        for j, e in enumerate(row):
            out[:, i, j] = _evaluate(e, f"{where}[{i}][{j}]", values, B)
    return out


def _forcing(system: PolynomialSystem, values: Mapping[str, np.ndarray], B: int) -> np.ndarray:
    """Generalised force per unit ``u``, ``u̇``, ``ü`` of every input, shape ``(B, 3, n, m)``."""
    dof_index = {d: i for i, d in enumerate(system.dofs)}
    forcing = np.zeros((B, 3, system.n_dofs, len(system.inputs)))
    for k, u in enumerate(system.inputs):
        for order, f in enumerate(("forcing", "forcing_rate", "forcing_acceleration")):
            for d, e in getattr(u, f):
                forcing[:, order, dof_index[d], k] += _evaluate(e, f"input {u.name}.{f}", values, B)
    return forcing


def _coordinate_weights(system: PolynomialSystem, values: Mapping[str, np.ndarray], B: int) -> np.ndarray:
    """Weights of the dofs in every coordinate (the dofs themselves first), shape ``(B, nc, n)``."""
    n = system.n_dofs
    dof_index = {d: i for i, d in enumerate(system.dofs)}
    coord_index = {c: i for i, c in enumerate(system.coordinate_names)}
    W = np.zeros((B, len(coord_index), n))
    for i in range(n):
        W[:, i, i] = 1.0
    for c in system.coordinates:
        for d, e in c.weights:
            W[:, coord_index[c.name], dof_index[d]] += _evaluate(e, f"coordinate {c.name}", values, B)
    return W


def _term_arrays(system: PolynomialSystem, values: Mapping[str, np.ndarray],
                 B: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The terms' ``coef (B, nt)``, ``acts (B, nt, n)``, powers ``pd, pv (nt, nc)`` and windows ``win (nt, 4)``."""
    n, nt = system.n_dofs, len(system.terms)
    dof_index = {d: i for i, d in enumerate(system.dofs)}
    coord_index = {c: i for i, c in enumerate(system.coordinate_names)}
    nc = len(coord_index)
    coef = np.zeros((B, nt))
    acts = np.zeros((B, nt, n))
    pd = np.zeros((nt, nc), dtype=np.int64)
    pv = np.zeros((nt, nc), dtype=np.int64)
    win = np.zeros((nt, 4))
    win[:, 0] = -1.0
    for t_i, t in enumerate(system.terms):
        if t.window is not None:
            c_name, kind, lo, hi = t.window
            win[t_i] = (coord_index[c_name], 1.0 if kind == "velocity" else 0.0, lo, hi)
        coef[:, t_i] = _evaluate(t.coefficient, f"term {t.name}.coefficient", values, B)
        for d, e in t.acts_on:
            acts[:, t_i, dof_index[d]] += _evaluate(e, f"term {t.name}.acts_on", values, B)
        for c, p in t.displacement:
            pd[t_i, coord_index[c]] += p
        for c, p in t.velocity:
            pv[t_i, coord_index[c]] += p
    return coef, acts, pd, pv, win


def _output_weights(system: PolynomialSystem, values: Mapping[str, np.ndarray], Bo: int) -> dict[str, np.ndarray]:
    """The outputs' weights ``out_q``, ``out_dq``, ``out_ddq`` ``(Bo, no, n)``, ``out_u (Bo, no, 3, m)`` and
    ``out_terms (Bo, no, nt)`` at ``values`` (parameter → ``(Bo,)``)."""
    n, m, nt, no = system.n_dofs, len(system.inputs), len(system.terms), len(system.outputs)
    dof_index = {d: i for i, d in enumerate(system.dofs)}
    input_index = {u.name: i for i, u in enumerate(system.inputs)}
    out_q = np.zeros((Bo, no, n))
    out_dq = np.zeros((Bo, no, n))
    out_ddq = np.zeros((Bo, no, n))
    out_u = np.zeros((Bo, no, 3, m))
    out_terms = np.zeros((Bo, no, nt))
    for o_i, o in enumerate(system.outputs):
        for arr, f in ((out_q, "displacement"), (out_dq, "velocity"), (out_ddq, "acceleration")):
            for d, e in getattr(o, f):
                arr[:, o_i, dof_index[d]] += _evaluate(e, f"output {o.name}.{f}", values, Bo)
        for order, f in enumerate(("input", "input_rate", "input_acceleration")):
            for k, e in getattr(o, f):
                out_u[:, o_i, order, input_index[k]] += _evaluate(e, f"output {o.name}.{f}", values, Bo)
        for key, e in o.terms:
            w = _evaluate(e, f"output {o.name}.terms", values, Bo)
            for t_i, t in enumerate(system.terms):
                if key == "*" or t.name == key:
                    out_terms[:, o_i, t_i] += w
    return {"out_q": out_q, "out_dq": out_dq, "out_ddq": out_ddq, "out_u": out_u, "out_terms": out_terms}
