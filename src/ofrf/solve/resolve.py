"""Which periodic response a point has: the stable-response resolver behind ``steady_state(response=...)``.

A nonlinear system can have several periodic orbits at one operating point,
and the one harmonic balance's Newton lands on depends on its start (the
default start, the linear response, is symmetric: it never leaves the
symmetric orbits of a symmetric system). The resolver looks further:

``"hb"``
    Harmonic balance from its default start. Where Newton and the amplitude
    continuation both fail, the point is reached by continuation from the
    nearest solved point of the batch (``HarmonicBalance(neighbour_seed=True)``,
    default); where that fails too, the orbit reached by the time domain from
    rest seeds Newton once more (``time_seed=True``, default).
``"from-rest"``
    The orbit the system settles on from static equilibrium: the time domain
    from rest, refined by harmonic balance (stability checked). Where the
    time domain diverges or does not settle, that is the point's status.
``"stable"``
    Every distinct stable periodic orbit found from a batch of starts — the
    HB default, the time domain from rest, and the time domain from the HB
    orbit shifted up and down by half its amplitude and from orbits of 1/4, 2
    and 6 times its amplitude at four phases each — each HB-refined and
    stability-checked, deduplicated. The point returns
    the HB orbit if it is stable, else the orbit from rest if stable, else
    the first stable one found; ``details["stable_orbits"]`` holds them all.
``"worst-stable"``
    As ``"stable"``, returning the stable orbit with the largest
    first-harmonic amplitude of ``objective`` (default: the first output):
    the orbit a design must allow for.

An ``unstable`` HB orbit is never the only answer where a stable one was
found; each point's message says which orbit was returned and how many
distinct stable ones were found.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from . import _codes as codes

from ..errors import ModelError, SolverOptionError
from ..excitation.signals import InputSpectrum
from ..model.numeric import NumericSystem
from ..status import Status
from ._run import Problem, run_strategy
from .harmonic_balance import HarmonicBalance, linear_response
from .harmonics import complex_to_real, real_to_complex
from .result import SteadyState
from .time_domain import TimeDomain

__all__ = ["RESPONSES", "resolve"]

RESPONSES = ("hb", "from-rest", "stable", "worst-stable")
_SAME_ORBIT = 1e-6  # two orbits are the same when their dof harmonics differ by less than this, relatively
#: time-domain starts of ``"stable"``: the HB orbit shifted up and down by this fraction of its amplitude
#: (onto the other side of a double well) …
_START_SHIFTS = (("up", 0.5), ("down", -0.5))
#: … and first-harmonic orbits of these multiples of its amplitude (inside, beyond and far beyond it: the
#: basins of smaller and larger orbits) …
_START_AMPLITUDES = (0.25, 2.0, 6.0)
#: … at this many phases, evenly spread over the cycle (quarter turns)
_START_PHASES = 4
_SEEDABLE = (Status.FAILED, Status.ILL_CONDITIONED)
_SOLVED = (Status.CONVERGED, Status.UNSTABLE, Status.UNCHECKED)


def _mask(status: Any, kinds: tuple[Status, ...]) -> np.ndarray:
    """Which points' status is one of ``kinds`` (compared in numpy's loop, not a Python one)."""
    arr = np.asarray(status, dtype=object)
    out = np.zeros(arr.shape, dtype=bool)
    for k in kinds:
        out |= arr == k
    return out


def _rows(status: Any, kinds: tuple[Status, ...]) -> np.ndarray:
    return np.flatnonzero(_mask(status, kinds))


def _pad(Q: np.ndarray, H: int) -> np.ndarray:
    out = np.zeros(Q.shape[:-1] + (H + 1,), dtype=complex)
    h = min(H, Q.shape[-1] - 1)
    out[..., : h + 1] = Q[..., : h + 1]
    return out


def _combine(B: int, pieces: list[tuple[SteadyState, np.ndarray, np.ndarray]], notes: list[str],
             extra: dict[str, Any]) -> SteadyState:
    """A result of ``B`` points whose rows ``dst`` come from rows ``src`` of each piece's result.

    Every point must be covered; ``notes[b]`` (if not empty) is appended to point ``b``'s message. The
    batch's own fields (values, frequency, model arrays) come from the first piece that holds the whole
    batch (a piece solved on a subset has only the subset's; with none, the caller sets them).
    """
    first = next((p[0] for p in pieces if p[0].size == B), pieces[0][0])
    H = max(p[0].dof_harmonics.shape[-1] - 1 for p in pieces)
    n = first.dof_harmonics.shape[1]
    Q = np.zeros((B, n, H + 1), dtype=complex)
    Y = {name: np.zeros((B, H + 1), dtype=complex) for name in first.output_names}
    status = np.empty(B, dtype=object)
    message = [""] * B
    used = np.zeros(B, dtype=int)
    residual = np.full(B, np.nan)
    iterations = np.zeros(B, dtype=int)
    mu = np.full((B, 2 * n), np.nan + 0j)
    for ss, src, dst in pieces:
        Q[dst] = _pad(ss.dof_harmonics[src], H)
        for name in Y:
            Y[name][dst] = _pad(ss.output_harmonics[name][src], H)
        status[dst] = ss.status[src]
        for s, d in zip(src, dst):
            message[d] = ss.message[s]
        used[dst] = np.asarray(ss.harmonics_used)[src]
        residual[dst] = np.asarray(ss.residual)[src]
        iterations[dst] = np.asarray(ss.iterations)[src]
        if ss.floquet_multipliers is not None:
            mu[dst] = ss.floquet_multipliers[src]
    message = tuple(m + notes[b] if notes[b] else m for b, m in enumerate(message))
    return SteadyState(system=first.system, excitation=first.excitation, method=first.method, values=first.values,
                       frequency=first.frequency, dof_harmonics=Q, output_harmonics=Y, status=status,
                       message=message, harmonics_used=used, residual=residual, iterations=iterations,
                       floquet_multipliers=mu, details=extra, _numeric=first._numeric, _spectrum=first._spectrum)


def _seedable(base: SteadyState) -> np.ndarray:
    """Points whose Newton failed (not those that converged at a fixed H too small for them: a better start
    cannot mend the truncation)."""
    bad = _mask(base.status, _SEEDABLE)
    trunc = base.details.get("truncation_failed")
    if trunc is not None and np.shape(trunc) == bad.shape:
        bad &= ~np.asarray(trunc, dtype=bool)
    return np.flatnonzero(bad)


def _seed_failed(hb: HarmonicBalance, base: SteadyState, problem: Problem) -> SteadyState:
    """Points where HB failed: Newton again from the orbit the time domain reaches from rest."""
    idx = _seedable(base)
    if idx.size == 0:
        return base
    sub = problem.take(idx)
    td = run_strategy(TimeDomain(), sub)
    ok = np.flatnonzero(td.converged)
    if ok.size == 0:
        return base
    again = run_strategy(hb, sub.take(ok), init=td.dof_harmonics[ok])
    good = _rows(again.status, _SOLVED)
    if good.size == 0:
        return base
    B = base.size
    notes = [""] * B
    for g in good:
        notes[idx[ok[g]]] = "; Newton seeded by the time domain from rest (HB from its own start had failed)"
    rest = np.setdiff1d(np.arange(B), idx[ok[good]])
    return _combine(B, [(base, rest, rest), (again, good, idx[ok[good]])], notes, dict(base.details))


_BLENDED = ("M", "C", "K", "forcing", "W", "coef", "acts")
_HOMOTOPY_ITER = 12  # Newton iterations per homotopy step
_NEIGHBOURS = 1  # solved points tried per failed point, nearest first
_HOMOTOPY_MIN_STEP = 1.0 / 64  # (a neighbour's branch that needs shorter steps folds or ends before the point)
_HOMOTOPY_FIRST_STEP = 0.25  # first step in s (a neighbour is near: a few steps reach it)
_HOMOTOPY_GROW, _HOMOTOPY_SHRINK = 1.5, 0.5  # step factors after a converged and after a failed Newton
_HOMOTOPY_MAX_STEPS = 200  # bound on the steps (the step bounds above reach s = 1 or give up far sooner)


def _homotopy(a: NumericSystem, sa: InputSpectrum, b: NumericSystem, sb: InputSpectrum,
              s: np.ndarray) -> tuple[NumericSystem, InputSpectrum]:
    """The problems ``(1 − s) a + s b`` (model arrays and input coefficients blended row by row)."""
    def mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        w = s.reshape((-1,) + (1,) * (x.ndim - 1))
        return (1.0 - w) * x + w * y

    arrays = {f: mix(getattr(a, f), getattr(b, f)) for f in _BLENDED}
    values = {k: mix(a.values[k], v) for k, v in b.values.items()}
    return replace(b, values=values, **arrays), InputSpectrum(mix(sa.omega, sb.omega), mix(sa.U, sb.U))


def _coordinates(numeric: NumericSystem, spectrum: InputSpectrum) -> np.ndarray:
    """Every point's parameters, frequency and input size, each scaled to its range over the batch, ``(B, d)``."""
    cols = [*numeric.values.values(), spectrum.omega, np.abs(spectrum.U).reshape(spectrum.size, -1).max(axis=1)]
    X = np.stack([np.asarray(c, dtype=float) for c in cols], axis=1)
    span = X.max(axis=0) - X.min(axis=0)
    return X[:, span > 0] / span[span > 0]


def _homotopy_march(hb: HarmonicBalance, start: tuple[NumericSystem, InputSpectrum, np.ndarray],
                    target: tuple[NumericSystem, InputSpectrum], H: int) -> tuple[np.ndarray, np.ndarray]:
    """Natural continuation in ``s`` from solved problems (``start``'s dof harmonics ``(F, n, H+1)``) to ``target``.

    Adaptive steps (×1.5 after a converged Newton, ½ after a failed one, given
    up below :data:`_HOMOTOPY_MIN_STEP`; see the ``_HOMOTOPY_*`` constants). Returns the harmonics at
    ``s = 1`` and which rows got there.
    """
    na, sa, Q = start
    nb, sb = target
    F = nb.size
    x = complex_to_real(_pad(Q, H))
    s = np.zeros(F)
    ds = np.full(F, _HOMOTOPY_FIRST_STEP)
    for _ in range(_HOMOTOPY_MAX_STEPS):
        idx = np.flatnonzero((s < 1.0) & (ds >= _HOMOTOPY_MIN_STEP))
        if idx.size == 0:
            break
        st = np.minimum(1.0, s[idx] + ds[idx])
        num, sp = _homotopy(na.take(idx), sa.take(idx), nb.take(idx), sb.take(idx), st)
        with np.errstate(all="ignore"):  # (a step that needs many iterations is too long: halve it instead)
            xn, code, *_ = hb._newton(num, sp, x[idx], H, max_iter=_HOMOTOPY_ITER)
        ok = code == codes.HB_CONVERGED
        s[idx[ok]] = st[ok]
        x[idx[ok]] = xn[ok]
        ds[idx] *= np.where(ok, _HOMOTOPY_GROW, _HOMOTOPY_SHRINK)
    return real_to_complex(x), s >= 1.0


def _seed_from_neighbours(hb: HarmonicBalance, base: SteadyState, problem: Problem) -> SteadyState:
    """Points where HB failed: continued from the nearest solved points of the batch, then Newton there."""
    numeric, spectrum = problem.numeric, problem.spectrum
    failed = _seedable(base)
    if failed.size == 0:
        return base
    solved = _rows(base.status, _SOLVED)
    if solved.size == 0:
        return base
    X = _coordinates(numeric, spectrum)
    dist = np.linalg.norm(X[failed, None, :] - X[None, solved, :], axis=2)
    order = np.argsort(dist, axis=1, kind="stable")
    H = int(np.max(np.asarray(base.harmonics_used)[solved]))
    pieces = []
    notes = [""] * base.size
    todo = np.arange(failed.size)  # rows of ``failed`` still unsolved
    for attempt in range(min(_NEIGHBOURS, solved.size)):
        if todo.size == 0:
            break
        tgt, nb = failed[todo], solved[order[todo, attempt]]
        Q, reached = _homotopy_march(hb, (numeric.take(nb), spectrum.take(nb), base.dof_harmonics[nb]),
                                     (numeric.take(tgt), spectrum.take(tgt)), H)
        if not reached.any():
            continue
        r = np.flatnonzero(reached)
        again = run_strategy(hb, problem.take(tgt[r]), init=Q[r])
        good = _rows(again.status, _SOLVED)
        pieces.append((again, good, tgt[r[good]]))
        for g in good:
            notes[tgt[r[g]]] = (f"; reached by continuation from the solved point {nb[r[g]]} of the batch "
                                "(HB from its own start had failed)")
        todo = np.setdiff1d(todo, todo[r[good]])
    if not pieces:
        return base
    done = np.concatenate([p[2] for p in pieces])
    rest = np.setdiff1d(np.arange(base.size), done)
    return _combine(base.size, [(base, rest, rest), *pieces], notes, dict(base.details))


def _refine(hb: HarmonicBalance, td: SteadyState, problem: Problem) -> SteadyState:
    """Harmonic balance from the orbits the time domain reached (the other points keep the time domain's
    result: they are no candidates, and Newton from no orbit would only cost)."""
    ok = np.flatnonzero(td.converged)
    if ok.size == td.size:
        return run_strategy(hb, problem, init=td.dof_harmonics)
    if ok.size == 0:
        return td
    sub = run_strategy(hb, problem.take(ok), init=td.dof_harmonics[ok])
    other = np.setdiff1d(np.arange(td.size), ok)
    return _combine(td.size, [(sub, np.arange(ok.size), ok), (td, other, other)], [""] * td.size, {})


def _amplitude_of(ss: SteadyState, objective: str) -> np.ndarray:
    return 2.0 * np.abs(ss.output_harmonics[objective][:, 1])


def resolve(hb: HarmonicBalance, problem: Problem, *, init: np.ndarray | None = None,
            chain: np.ndarray | None = None, response: str, objective: str | None) -> SteadyState:
    """The response of every point as chosen by ``response`` (see the module docstring).

    Parameters
    ----------
    hb
        The harmonic-balance strategy (its options apply to every refinement).
    problem
        The problem, its evaluated arrays and the outputs computed.
    init, chain
        HB's start and natural-continuation flags for its default solve.
    response
        One of :data:`RESPONSES`.
    objective
        Output ranked by ``"worst-stable"`` (default: the first output computed).

    Raises
    ------
    SolverOptionError
        Unknown ``response``, an ``objective`` that is not computed, or stability switched off where
        the response needs it.
    """
    names = problem.names
    if response not in RESPONSES:
        raise SolverOptionError(f"unknown response {response!r} (responses: {', '.join(RESPONSES)})")
    if objective is not None and (not isinstance(objective, str) or objective not in names):
        raise ModelError(f"objective must be one of the outputs computed ({', '.join(names)}), got {objective!r}")
    base = run_strategy(hb, problem, init=init, chain=chain)
    if hb.neighbour_seed:
        base = _seed_from_neighbours(hb, base, problem)
    if hb.time_seed:
        base = _seed_failed(hb, base, problem)
    if response == "hb":
        return base
    if not hb.stability:
        raise SolverOptionError(f"response={response!r} needs the stability check (stability=true)")
    td, cands = _candidates(hb, base, problem, all_starts=response != "from-rest")
    return _choose(base.size, cands, td, response, objective or names[0] if names else None)


def _candidates(hb: HarmonicBalance, base: SteadyState, problem: Problem, *,
                all_starts: bool) -> tuple[SteadyState, list[tuple[str, SteadyState, np.ndarray]]]:
    """The time domain from rest, and the candidate orbits ``(label, HB-refined result, valid per point)``:
    ``base`` (HB), the orbit from rest and, with ``all_starts``, the orbits from :func:`_starts`."""
    B = base.size
    cands: list[tuple[str, SteadyState, np.ndarray]] = [("harmonic balance", base, np.ones(B, dtype=bool))]
    td = run_strategy(TimeDomain(), problem)
    rest = _refine(hb, td, problem)
    cands.append(("from rest", rest, td.converged))
    if all_starts:
        for label, Q0 in _starts(base, problem):
            tdp = run_strategy(TimeDomain(), problem, init=Q0)
            ref = _refine(hb, tdp, problem)
            cands.append((f"time domain from {label}", ref, tdp.converged))
    return td, cands


def _starts(base: SteadyState, problem: Problem) -> list[tuple[str, np.ndarray]]:
    """The time-domain starts of ``"stable"``: ``(label, complex dof harmonics (B, n, H+1))`` built from the
    HB orbit (the linear response where HB found none), shifted and at other amplitudes and phases."""
    Qb = base.dof_harmonics.copy()
    have = _mask(base.status, _SOLVED)
    if not have.all():
        Ql = _pad(linear_response(problem.numeric, problem.spectrum, Qb.shape[-1] - 1), Qb.shape[-1] - 1)
        Qb[~have] = Ql[~have]
    size = 2.0 * np.abs(Qb[:, :, 1:]).sum(axis=2)  # (B, n) amplitude bound per dof
    starts = []
    for way, shift in _START_SHIFTS:
        Q0 = Qb.copy()
        Q0[:, :, 0] += shift * size
        starts.append((f"the HB orbit shifted {way}", Q0))
    # states spread over the phase plane of every dof: amplitude r times the HB orbit's, four phases
    for r in _START_AMPLITUDES:
        for quarter in range(_START_PHASES):
            Q0 = np.zeros_like(Qb)
            Q0[:, :, 1] = 0.5 * r * size * np.exp(2j * np.pi * quarter / _START_PHASES)
            starts.append((f"amplitude {r:g}x the HB orbit's, phase {360 * quarter // _START_PHASES} deg", Q0))
    return starts


def _choose(B: int, cands: list[tuple[str, SteadyState, np.ndarray]], td: SteadyState, response: str,
            objective: str | None) -> SteadyState:
    """Distinct stable orbits per point, and the one ``response`` returns."""
    H = max(c[1].dof_harmonics.shape[-1] - 1 for c in cands)
    Qs = [_pad(c[1].dof_harmonics, H) for c in cands]
    amps = [_amplitude_of(c[1], objective) if objective else np.zeros(B) for c in cands]
    pieces: dict[int, list[int]] = {}  # candidate → the points that return its orbit
    notes = [""] * B
    orbits: list[np.ndarray] = []
    counts = np.zeros(B, dtype=int)
    sources: list[str] = []
    td_rows: list[int] = []
    for b in range(B):
        found: list[int] = []  # candidate index of each distinct stable orbit
        for k, (_, ss, valid) in enumerate(cands):
            if not valid[b] or ss.status[b] is not Status.CONVERGED:
                continue
            q = Qs[k][b]
            scale = max(float(np.abs(q).max()), 1e-300)
            if all(np.abs(q - Qs[j][b]).max() > _SAME_ORBIT * scale for j in found):
                found.append(k)
        counts[b] = len(found)
        orbits.append(np.stack([Qs[k][b] for k in found]) if found else np.zeros((0,) + Qs[0].shape[1:], complex))
        if response == "from-rest":
            pick = 1 if 1 in found else None
            if pick is None and not cands[1][2][b]:
                td_rows.append(b)
                sources.append("time domain from rest (no periodic orbit reached)")
                continue
        elif response == "worst-stable":
            pick = max(found, key=lambda k: amps[k][b]) if found else None
        else:
            pick = found[0] if found else None
        if pick is None:
            pick = 1 if response == "from-rest" else 0
            notes[b] = (f"; no stable periodic orbit found from {len(cands)} starts" if response != "from-rest"
                        else "; the orbit reached from rest is not stable under harmonic balance's check")
        else:
            notes[b] = (f"; orbit returned: {cands[pick][0]} ({counts[b]} distinct stable orbit"
                        f"{'s' if counts[b] != 1 else ''} found from {len(cands)} starts)")
        sources.append(cands[pick][0])
        pieces.setdefault(pick, []).append(b)
    parts = [(cands[k][1], np.array(rows), np.array(rows)) for k, rows in pieces.items()]
    if td_rows:
        parts.append((td, np.array(td_rows), np.array(td_rows)))
    extra = {"response": response, "stable_orbits": tuple(orbits), "orbit_count": counts,
             "orbit_source": tuple(sources)}
    out = _combine(B, parts, notes, extra)
    if td_rows:  # no orbit was reached from rest there: no numbers either
        rows = np.array(td_rows)
        out.dof_harmonics[rows] = np.nan
        for Y in out.output_harmonics.values():
            Y[rows] = np.nan
    return out
