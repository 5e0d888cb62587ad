"""Harmonic probing of a :class:`~ofrf.model.system.PolynomialSystem`.

The engine behind :func:`~ofrf.volterra.gfrf.gfrf` and
:func:`~ofrf.volterra.spectrum.output_spectrum`.

Method
------
Drive the system with a formal sum of exponentials ``u = Σ_i ε_i e^{jω_i t}``
(``r`` *types* ``ω_i``; the ``ε_i`` are independent formal amplitudes) and
expand every signal as a power series in the ``ε``:
``x(t) = Σ_c X̄(c) ε^c e^{j (c·ω) t}`` over count vectors ``c ∈ ℕ^r``. The
coefficient ``X̄(c)`` of a count vector of total order ``n = |c|`` is the
symmetrised GFRF weighted by the number of distinct orderings,

    X̄(c) = n! / (c_1! ⋯ c_r!) · H_n(ω_1 (c_1 times), …, ω_r (c_r times)),

and in this normalisation products of signals are plain convolutions over
count vectors, ``(fg)‾(c) = Σ_{a+b=c} f̄(a) ḡ(b)``, which is the symmetrised
probing recursion with repeated frequencies handled exactly. Order by order,

    L(j c·ω) X̄(c) = B(j c·ω) [|c| = 1]  −  Σ_t ℓ_t c_t Π̄_t(c),

with ``L(s) = M s² + C s + K``, ``B(s) = B0 + B1 s + B2 s²`` the input
column and ``Π̄_t`` the convolution of the term's factors (coordinate
displacements ``W_j X̄`` and velocities ``j(c·ω) W_j X̄``). Products of factor
multisets are memoised and shared between terms (``y'^2 y`` reuses ``y'^2``).

Two choices of types cover everything:

* a GFRF at an arbitrary tuple ``(ω_1, …, ω_n)``: ``n`` types with counts 0 or
  1 (the subsets of the tuple) — exact whether or not frequencies repeat;
* a single tone or a multitone: types ``±k ω`` with any counts up to the
  order (the single-tone fast path has just two types).

Every coefficient is kept as an exact polynomial of the chosen nonlinear
parameters: arrays whose axis ``-2`` runs over the monomials that the model
structure allows at that order (the parametric characteristics).

Cost
----
All states of one order are processed together in numpy. For a tuple of
``n`` distinct types the work grows like ``3^n`` (pairs of a subset and a
sub-subset); for a single tone to order ``N`` like ``N^4/24`` state pairs, so
order 9 is a few hundred vectorised products. Times a factor for the number
of parameter monomials (pairs of monomials per product).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ModelError
from ..model.numeric import dynamic_stiffness
from ..model.system import PolynomialSystem
from .polynomial import MonomialBasis, expr_polynomial

__all__ = ["ProbeModel", "ProbeResult", "StateSet", "probe"]

#: condition number of L(jΩ) above which a probing solve is ill-conditioned (its coefficients would keep fewer
#: than about 4 of the 16 significant digits): the GFRFs and spectra flag such points ``ill-conditioned``
COND_LIMIT = 1e12


# ---------------------------------------------------------------------------
# count-vector states
# ---------------------------------------------------------------------------
def _compositions(total: int, caps: Sequence[int]) -> list[tuple[int, ...]]:
    """All count vectors with the given total and ``c_i ≤ caps[i]`` (lexicographic, descending)."""
    out: list[tuple[int, ...]] = []

    def rec(i: int, left: int, prefix: tuple[int, ...]) -> None:
        if i == len(caps) - 1:
            if left <= caps[i]:
                out.append(prefix + (left,))
            return
        rest = sum(caps[i + 1:])
        for v in range(min(left, caps[i]), max(0, left - rest) - 1, -1):
            rec(i + 1, left - v, prefix + (v,))

    if caps:
        rec(0, total, ())
    return out


class StateSet:
    """Count vectors ``c`` with ``1 ≤ |c| ≤ order`` and ``c_i ≤ caps[i]``, grouped by order.

    Parameters
    ----------
    n_types
        Number of types ``r``.
    order
        Highest total order ``N``.
    caps
        Per-type maximum count (default ``order``: no limit beyond the total).
    """

    def __init__(self, n_types: int, order: int, caps: Sequence[int] | None = None) -> None:
        self.n_types = int(n_types)
        self.order = int(order)
        self.caps = tuple(int(c) for c in (caps if caps is not None else [order] * n_types))
        self.by_order: dict[int, np.ndarray] = {}
        self.position: dict[int, dict[tuple[int, ...], int]] = {}
        for m in range(1, self.order + 1):
            states = _compositions(m, self.caps)
            self.by_order[m] = np.array(states, dtype=np.int64).reshape(len(states), self.n_types)
            self.position[m] = {s: i for i, s in enumerate(states)}
        self._triples: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}

    def count(self, m: int) -> int:
        """Number of states of order ``m``.

        Parameters
        ----------
        m
            Total order ``|c|`` (0 outside ``1…order``).
        """
        return self.by_order[m].shape[0] if m in self.by_order else 0

    def triples(self, ma: int, mb: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Splits ``c = a + b`` with ``|a| = ma``, ``|b| = mb``.

        Parameters
        ----------
        ma, mb
            Orders of the two parts (``ma + mb ≤ order``).

        Returns
        -------
        c_pos, a_pos, b_pos
            Positions of ``c`` (order ``ma + mb``), ``a`` and ``b`` in their
            orders, sorted by ``c_pos``.
        starts
            First index of every ``c`` (each state has at least one split).
        """
        key = (ma, mb)
        if key not in self._triples:
            m = ma + mb
            pa, pb = self.position[ma], self.position[mb]
            cs, as_, bs = [], [], []
            for ci, c in enumerate(self.by_order[m]):
                caps = tuple(int(x) for x in c)
                for a in _compositions(ma, caps):
                    b = tuple(int(x) - y for x, y in zip(c, a))
                    cs.append(ci)
                    as_.append(pa[a])
                    bs.append(pb[b])
            c_pos = np.array(cs, dtype=np.int64)
            starts = np.flatnonzero(np.r_[True, c_pos[1:] != c_pos[:-1]])
            self._triples[key] = (c_pos, np.array(as_, dtype=np.int64), np.array(bs, dtype=np.int64), starts)
        return self._triples[key]


# ---------------------------------------------------------------------------
# the model
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class _TermSpec:
    index: int
    factors: tuple[int, ...]  # sorted factor ids
    coef_ids: tuple[int, ...]
    coef: np.ndarray  # (kc, B) real
    acts: np.ndarray  # (B, n)


class ProbeModel:
    """Numeric linear part and polynomial nonlinear terms of a system, ready for probing.

    Parameters
    ----------
    system
        The model.
    params
        Names of the nonlinear parameters kept symbolic (they may only occur
        in nonlinear-term coefficients). Default: none (every coefficient
        numeric).
    input
        The excited input (default: the model's only input).
    values
        Batch values of other parameters (name → scalar or ``(B,)``).

    Raises
    ------
    ModelError
        Unknown names, or a symbolic parameter in the linear part of the model.
    """

    def __init__(self, system: PolynomialSystem, *, params: Sequence[str] = (), input: str | None = None,
                 values: Mapping[str, Any] | None = None) -> None:
        params = tuple(params)
        system.check_parameter_names(params)
        if len(set(params)) != len(params):
            raise ModelError(f"params: repeated name in {', '.join(params)}")
        check_polynomial_parameters(system, params)
        windowed = [t.name for t in system.terms if t.window is not None]
        if windowed:
            raise ModelError(f"term '{windowed[0]}' is piecewise (it has a window): the Volterra series needs "
                             "polynomial terms; use the harmonic balance or the time domain")
        self.system = system
        self.params = params
        self.basis = MonomialBasis(params)
        numeric = system.numeric(values)
        self.numeric = numeric
        self.size = numeric.size
        self.n = numeric.n
        u = system.input(input)
        self.input_index = system.input_names.index(u.name)
        self.input_name = u.name
        self.B_cols = numeric.forcing[:, :, :, self.input_index]  # (B, 3, n)
        self.param_values = np.array([numeric.values[p] for p in params]).reshape(len(params), self.size)

        factor_ids: dict[tuple[int, int], int] = {}
        terms = []
        for t_i, t in enumerate(system.terms):
            fl: list[int] = []
            for kind, powers in ((0, t.displacement), (1, t.velocity)):
                for cname, p in powers:
                    key = (system.coordinate_names.index(cname), kind)
                    fid = factor_ids.setdefault(key, len(factor_ids))
                    fl += [fid] * p
            poly = expr_polynomial(t.coefficient, params, numeric.values, self.size)
            ids = tuple(self.basis.id(m) for m in poly)
            order = np.argsort(ids)
            ids_sorted = tuple(ids[i] for i in order)
            coef = np.array([list(poly.values())[i] for i in order]).reshape(len(ids), self.size)
            terms.append(_TermSpec(t_i, tuple(sorted(fl)), ids_sorted, coef, numeric.acts[:, t_i, :]))
        self.factors = tuple(sorted(factor_ids, key=factor_ids.get))  # fid -> (coordinate index, kind)
        self.terms = tuple(terms)


def default_polynomial_parameters(system: PolynomialSystem) -> tuple[str, ...]:
    """Parameters of nonlinear-term coefficients that occur nowhere else (the default symbolic set)."""
    linear: set[str] = set()
    for where, e in system._expressions():
        if not (where.startswith("terms[") and where.endswith(".coefficient")):
            linear |= e.symbols()
    return tuple(p for p in system.nonlinear_parameters if p not in linear)


def check_polynomial_parameters(system: PolynomialSystem, params: Sequence[str]) -> None:
    """Raise :class:`ModelError` if a parameter of ``params`` occurs outside nonlinear-term coefficients."""
    chosen = set(params)
    if not chosen:
        return
    for where, e in system._expressions():
        if where.startswith("terms[") and where.endswith(".coefficient"):
            continue
        bad = e.symbols() & chosen
        if bad:
            raise ModelError(
                f"parameter '{sorted(bad)[0]}' occurs in {where}; the Volterra series is a polynomial only in "
                "parameters of nonlinear-term coefficients (keep linear parameters numeric)"
            )


# ---------------------------------------------------------------------------
# the recursion
# ---------------------------------------------------------------------------


@dataclass(kw_only=True)
class ProbeResult:
    """Coefficients ``X̄(c)`` of the probing expansion.

    Attributes
    ----------
    model, states
        What was probed.
    type_frequencies
        ``(B, r)`` angular frequencies of the types, rad/s.
    dofs
        order → ``(ids, values)`` with values ``(ns, k, B, n)`` complex.
    terms
        term index → order → ``(ids, values (ns, k, B))``: ``c_t Π̄_t``.
    condition
        Largest condition number of ``L(j c·ω)`` met, per point ``(B,)``.
    """

    model: ProbeModel
    states: StateSet
    type_frequencies: np.ndarray
    dofs: dict[int, tuple[tuple[int, ...], np.ndarray]]
    terms: dict[int, dict[int, tuple[tuple[int, ...], np.ndarray]]]
    condition: np.ndarray
    _outputs: dict[str, dict[int, tuple[tuple[int, ...], np.ndarray]]] = field(default_factory=dict)

    def frequencies(self, m: int) -> np.ndarray:
        """``c·ω`` of the states of order ``m``, shape ``(ns, B)``, rad/s.

        Parameters
        ----------
        m
            Order of the states.
        """
        return self.states.by_order[m] @ self.type_frequencies.T

    def output(self, name: str) -> dict[int, tuple[tuple[int, ...], np.ndarray]]:
        """order → ``(ids, values (ns, k, B))`` of the output ``name`` (orders with no contribution absent).

        Parameters
        ----------
        name
            Output name of the probed model (computed once, then cached).
        """
        if name not in self._outputs:
            self._outputs[name] = self._compute_output(name)
        return self._outputs[name]

    def _compute_output(self, name: str) -> dict[int, tuple[tuple[int, ...], np.ndarray]]:
        model = self.model
        numeric = model.numeric
        o = model.system.output_names.index(name) if name in model.system.output_names else None
        if o is None:
            model.system.output(name)  # raises with the list of outputs
        B = self.type_frequencies.shape[0]
        wq = np.broadcast_to(numeric.out_q[:, o, :], (B, model.n))
        wv = np.broadcast_to(numeric.out_dq[:, o, :], (B, model.n))
        wa = np.broadcast_to(numeric.out_ddq[:, o, :], (B, model.n))
        wu = np.broadcast_to(numeric.out_u[:, o, :, model.input_index], (B, 3))
        wt = np.broadcast_to(numeric.out_terms[:, o, :], (B, len(model.terms)))
        out: dict[int, tuple[tuple[int, ...], np.ndarray]] = {}
        for m in range(1, self.states.order + 1):
            pieces = []
            s = 1j * self.frequencies(m)[:, None, :]  # (ns, 1, B)
            if m in self.dofs:
                ids, X = self.dofs[m]
                lin = (np.einsum("skbn,bn->skb", X, wq) + s * np.einsum("skbn,bn->skb", X, wv)
                       + s**2 * np.einsum("skbn,bn->skb", X, wa))
                pieces.append((ids, lin))
            if m == 1 and np.any(wu):
                direct = wu[None, None, :, 0] + s * wu[None, None, :, 1] + s**2 * wu[None, None, :, 2]
                pieces.append(((0,), np.broadcast_to(direct, (self.states.count(1), 1, B)).astype(complex)))
            for t_i, by_order in self.terms.items():
                if m in by_order and np.any(wt[:, t_i]):
                    ids, T = by_order[m]
                    pieces.append((ids, T * wt[None, None, :, t_i]))
            if pieces:
                out[m] = _sum_pieces(model.basis, pieces)
        return out


_Piece = tuple[tuple[int, ...], np.ndarray]


def _sum_pieces(basis: MonomialBasis, pieces: list[_Piece]) -> _Piece:
    """Sum arrays whose axis 1 runs over different monomial ids, on the union of the ids."""
    ids = tuple(sorted(set().union(*[set(p[0]) for p in pieces])))
    total = None
    for pid, v in pieces:
        e = basis.embed(pid, v, ids, axis=1)
        total = e if total is None else total + e
    return ids, total


def probe(model: ProbeModel, type_frequencies: np.ndarray, states: StateSet) -> ProbeResult:
    """Run the probing recursion.

    Parameters
    ----------
    model
        The prepared model (batch size 1 or ``B``).
    type_frequencies
        Angular frequency of every type, rad/s, shape ``(B, r)``.
    states
        The count vectors to compute (``states.n_types == r``).

    Returns
    -------
    ProbeResult
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _probe(model, type_frequencies, states)


def _probe(model: ProbeModel, type_frequencies: np.ndarray, states: StateSet) -> ProbeResult:
    W_freq = np.asarray(type_frequencies, dtype=float)
    B = W_freq.shape[0]
    if model.size not in (1, B):
        raise ModelError(f"{model.size} parameter points for {B} frequency points")
    rec = _Recursion(model, W_freq, states)
    for m in range(1, states.order + 1):
        if states.count(m) == 0:
            continue
        if m == 1:
            rec.first_order()
        else:
            rec.higher_order(m)
    return ProbeResult(model=model, states=states, type_frequencies=W_freq, dofs=rec.dofs, terms=rec.term_out,
                       condition=rec.cond)


class _Recursion:
    """State of one probing run: the batch-broadcast linear part, the coefficients so far, the caches.

    Parameters
    ----------
    model
        The prepared model (batch size 1 or ``B``).
    W_freq
        Angular frequency of every type, rad/s, ``(B, r)``.
    states
        The count vectors to compute.
    """

    def __init__(self, model: ProbeModel, W_freq: np.ndarray, states: StateSet) -> None:
        B = W_freq.shape[0]
        numeric = model.numeric
        n = model.n
        self.model, self.states, self.W_freq, self.B, self.n = model, states, W_freq, B, n
        self.M = np.broadcast_to(numeric.M, (B, n, n))
        self.C = np.broadcast_to(numeric.C, (B, n, n))
        self.K = np.broadcast_to(numeric.K, (B, n, n))
        self.Wc = np.broadcast_to(numeric.W, (B,) + numeric.W.shape[1:])
        self.Bc = np.broadcast_to(model.B_cols, (B, 3, n))
        self.basis = model.basis
        #: largest condition number of ``L(jΩ)`` met, per point ``(B,)``
        self.cond = np.ones(B)
        #: order → ``(ids, values (ns, k, B, n))``
        self.dofs: dict[int, _Piece] = {}
        #: term index → order → ``(ids, values (ns, k, B))``
        self.term_out: dict[int, dict[int, _Piece]] = {t.index: {} for t in model.terms}
        self._factor_cache: dict[tuple[int, int], _Piece | None] = {}
        self._prod_cache: dict[tuple[tuple[int, ...], int], _Piece | None] = {}

    def freqs(self, m: int) -> np.ndarray:
        """``c·ω`` of the states of order ``m``, ``(ns, B)``, rad/s."""
        return self.states.by_order[m] @ self.W_freq.T  # (ns, B)

    def solve(self, m: int, rhs: np.ndarray) -> np.ndarray:
        """``L(jΩ)^{-1} rhs`` for rhs ``(ns, k, B, n)``, recording the condition numbers met."""
        M, C, K, cond = self.M, self.C, self.K, self.cond
        w = self.freqs(m)[:, :, None, None]
        Z = dynamic_stiffness(K[None], M[None], C[None], w)  # (ns, B, n, n)
        if self.n == 1:
            z = Z[..., 0, 0]  # (ns, B)
            with np.errstate(divide="ignore", invalid="ignore"):
                scale = np.abs(K[None, :, 0, 0]) + np.abs(w[..., 0, 0]) ** 2 * np.abs(M[None, :, 0, 0]) + np.abs(
                    w[..., 0, 0] * C[None, :, 0, 0])
                c = np.where(np.abs(z) > 0, scale / np.abs(z), np.inf)
            np.maximum(cond, c.max(axis=0), out=cond)
            safe = np.where(np.abs(z) > 0, z, 1.0)
            return rhs / safe[:, None, :, None]
        c = np.linalg.cond(Z)
        c = np.where(np.isfinite(c), c, np.inf)
        np.maximum(cond, c.max(axis=0), out=cond)
        rt = np.moveaxis(rhs, 1, -1)  # (ns, B, n, k)
        try:
            x = np.linalg.solve(Z, rt)
        except np.linalg.LinAlgError:
            x = np.linalg.pinv(Z) @ rt
        return np.moveaxis(x, -1, 1)

    def factor(self, fid: int, m: int) -> _Piece | None:
        """Order-``m`` coefficients of factor ``fid`` (a coordinate displacement or velocity), memoised."""
        key = (fid, m)
        if key not in self._factor_cache:
            if m not in self.dofs:
                self._factor_cache[key] = None
            else:
                coord, kind = self.model.factors[fid]
                ids, X = self.dofs[m]
                z = np.einsum("skbn,bn->skb", X, self.Wc[:, coord, :])
                if kind:
                    z = z * (1j * self.freqs(m))[:, None, :]
                self._factor_cache[key] = (ids, z)
        return self._factor_cache[key]

    def product(self, key: tuple[int, ...], m: int) -> _Piece | None:
        """Order-``m`` coefficients of the product of the factors ``key`` (sorted ids), memoised."""
        if len(key) == 1:
            return self.factor(key[0], m)
        ck = (key, m)
        if ck in self._prod_cache:
            return self._prod_cache[ck]
        prefix, last = key[:-1], key[-1]
        pieces = []
        for ma in range(len(prefix), m):
            mb = m - ma
            A = self.product(prefix, ma)
            S = self.factor(last, mb)
            if A is None or S is None:
                continue
            c_pos, a_pos, b_pos, starts = self.states.triples(ma, mb)
            ids, P = self.basis.multiply(A[0], A[1][a_pos], S[0], S[1][b_pos])
            pieces.append((ids, np.add.reduceat(P, starts, axis=0)))
        res = _sum_pieces(self.basis, pieces) if pieces else None
        self._prod_cache[ck] = res
        return res

    def first_order(self) -> None:
        """Order 1: ``X̄ = L(jω_i)^{-1} B(jω_i)`` for every type."""
        Bc = self.Bc
        s = 1j * self.freqs(1)[:, :, None]  # (r, B, 1)
        F = Bc[None, :, 0, :] + s * Bc[None, :, 1, :] + s**2 * Bc[None, :, 2, :]  # (r, B, n)
        self.dofs[1] = ((0,), self.solve(1, F[:, None, :, :].astype(complex)))

    def higher_order(self, m: int) -> None:
        """Order ``m ≥ 2``: the terms' products of lower orders, then ``L(j c·ω)^{-1}`` of their sum."""
        B, n, basis = self.B, self.n, self.basis
        pieces = []
        for t in self.model.terms:
            if len(t.factors) > m or not t.coef_ids:
                continue
            P = self.product(t.factors, m)
            if P is None:
                continue
            coef = np.broadcast_to(t.coef, (len(t.coef_ids), B))[None]  # (1, kc, B)
            ids, T = basis.multiply(t.coef_ids, coef, P[0], P[1])
            self.term_out[t.index][m] = (ids, T)
            acts = np.broadcast_to(t.acts, (B, n))
            if np.any(acts):
                pieces.append((ids, -T[..., None] * acts[None, None, :, :]))
        if pieces:
            ids, rhs = _sum_pieces(basis, pieces)
            self.dofs[m] = (ids, self.solve(m, rhs))


#: Largest number of (state, split) pairs and of monomial-pair products a probing run may need.
MAX_SPLITS = 2_000_000
MAX_WORK = 2_000_000_000


def check_cost(n_types: int, order: int, model: ProbeModel) -> None:
    """Raise :class:`ModelError` when a probing run would take minutes or more.

    The number of (state, split) pairs of all count vectors up to ``order``
    over ``n_types`` types is ``C(order + 2 r, 2 r)``; each costs about
    ``k²`` monomial products for ``k`` monomials of the symbolic parameters,
    bounded here by all monomials up to the largest degree the terms can
    reach at that order.
    """
    import math

    splits = math.comb(order + 2 * n_types, 2 * n_types)
    d_min = min((sum(p for _, p in t.displacement) + sum(p for _, p in t.velocity) for t in model.system.terms),
                default=2)
    coef_deg = max((sum(m) for t in model.terms for m in (model.basis.monomial(i) for i in t.coef_ids)), default=0)
    degree = coef_deg * max(order - 1, 0) // max(d_min - 1, 1)
    k = math.comb(degree + len(model.params), len(model.params)) if model.params else 1
    work = splits * k * k
    if splits > MAX_SPLITS or work > MAX_WORK:
        tones = n_types // 2
        raise ModelError(
            f"order {order} with {tones} tone(s) and {len(model.params)} symbolic parameter(s) needs about "
            f"{splits:.2g} state splits × {k}² monomial products: too costly (limits {MAX_SPLITS:.0e}, "
            f"{MAX_WORK:.0e}); lower the order, the number of tones or of symbolic parameters"
        )


@functools.lru_cache(maxsize=64)
def state_set(n_types: int, order: int, caps: tuple[int, ...] | None = None) -> StateSet:
    """A shared :class:`StateSet` (its split tables are built once per process and reused)."""
    return StateSet(n_types, order, caps)


def all_subsets(n: int) -> StateSet:
    """States for a GFRF at a tuple of ``n`` frequencies: the subsets of the tuple."""
    return state_set(n, n, (1,) * n)

