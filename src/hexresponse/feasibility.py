"""Feasibility, forced-zero forces and an interior point: by construction where the model
allows it, by linear programming (HiGHS) otherwise.

The force polytope {f >= 0 : A f = b} may be empty (the case is infeasible), and some
forces may vanish in every state (with p2 = 0, everything outside the downward
triangle from the load). Samplers move inside the affine hull of the remaining forces.

Most cases are decided without an LP, in O(N P) (docs/model.md, "Deciding feasibility"):
- infeasible if p1 < W_ext(0)/sqrt3: the end grains of the top row cannot balance;
- feasible in the q-model regime (rigid wall, p2 = 0, F/p1 <= sqrt3/2): every q is a state;
- feasible if a state built row by row in q-coordinates (`QMap.constructed`) keeps every
  lateral >= 0. Built with every free q strictly inside (0, 1) and every lateral > 0, that
  state is also a relative-interior point: the forces it leaves at zero are exactly those of
  grains no load reaches, which vanish in every state.
Only what none of these decides goes to the LP, and `check_feasible` can keep its answer in
a cache so that a config is never solved twice.
"""
from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from .forces import ForceSystem, make_system
from .geometry import SQRT3
from .qcoords import QMap

log = logging.getLogger(__name__)

LP_SECONDS = 60.0  # the config-time LP gives up after this (a case that needs more is refused, by name)


class InfeasibleCase(ValueError):
    """The case admits no non-negative force state in equilibrium."""


def describe_case(system: ForceSystem) -> str:
    pk, ld = system.packing, system.loads
    return (f"case N={pk.N}, P={pk.P}, p1={ld.p1:g}, p2={ld.p2:g}, F={ld.F:g}, "
            f"right_wall={pk.right_wall}" + (f", mu={system.mu:g}" if system.mu else ""))


@dataclass
class Hull:
    """What the LP found: which forces can be positive, and a point well inside."""

    system: ForceSystem
    positive: np.ndarray      # bool per variable: positive in some state
    interior: np.ndarray      # a state with every `positive` force >= margin
    margin: float

    @property
    def n_free(self) -> int:
        return int(self.positive.sum())


def _scale(system: ForceSystem) -> float:
    """The largest load: what relative tolerances on forces are relative to."""
    ld = system.loads
    return max(ld.p1, ld.p2, ld.F) or ld.unit


def in_units(system: ForceSystem) -> ForceSystem:
    """The same system with its loads in their own unit (`forces.Loads.unit`, a power of two):
    what the LPs solve, so that HiGHS's absolute tolerances meet forces of order one."""
    if system.loads.unit == 1.0:
        return system
    return make_system(system.packing, system.loads.in_units(), system.mu)


def _lp(c, A_eq, b_eq, bounds, A_ub=None, b_ub=None, options=None):
    # imported here: most packings' hulls are constructed, and scipy.optimize adds 0.5 s to every job
    from scipy.optimize import linprog
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs", options=options)
    if res.status == 4:  # numerical trouble, seen in HiGHS's presolve on frictional systems: solve it unreduced
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs",
                      options={**(options or {}), "presolve": False})
    return res


def _end_grains_fail(system: ForceSystem) -> bool:
    return end_grain_slack(system) < -1e-12 * _scale(system)


def _infeasibility_reason(system: ForceSystem) -> str:
    ld = system.loads
    if not system.mu and _end_grains_fail(system):
        return (f"the end grains of the top row cannot balance: they need p1 >= p2/sqrt3 = "
                f"{ld.p1 - end_grain_slack(system):.4g}")
    return ("no non-negative contact forces balance every grain "
            f"(the overload F/p1 = {ld.F / max(ld.p1, 1e-300):.3g} is too large for a packing this narrow, "
            "or the pressures are incompatible)")


@dataclass(frozen=True)
class Verdict:
    """Whether a case admits a state, and how that was decided."""

    feasible: bool
    how: str       # "end grains", "q-model regime", "constructed state" or "linear program"
    reason: str = ""


def end_grain_slack(system: ForceSystem) -> float:
    """p1 - W_ext/sqrt3 on the top row's end grains: their only diagonal carries their whole
    load, and its push must not exceed the piston's (negative: infeasible; zero: that
    lateral is forced to 0)."""
    top = system.loads.top_load(system.packing)
    return system.loads.p1 - max(top[0], top[-1]) / SQRT3


def in_qmodel_regime(system: ForceSystem) -> bool:
    """Rigid wall, p2 = 0 and F/p1 <= sqrt3/2, no friction: no lateral can bind, every q is a state."""
    ld = system.loads
    return not system.mu and system.packing.right_wall == "rigid" and ld.p2 == 0 and ld.F <= (SQRT3 / 2) * ld.p1


def constructed_state(system: ForceSystem, q_wish: np.ndarray | None = None, mirror: bool = True,
                      floor_fraction: float = 0.5) -> np.ndarray:
    """A force vector with A f = b built in q-coordinates (`QMap.constructed`): its free q's
    near `q_wish` (1/2 by default), its laterals kept >= floor_fraction of the end grains'
    slack where a free q can do it. Mirror-symmetric unless `mirror` is False (the piston wall
    needs it). Callers check its sign. With friction: the frictionless state, with t = 0."""
    if system.mu:
        return system.embed(constructed_state(system.frictionless, q_wish, mirror, floor_fraction))
    qmap = QMap(system)
    if q_wish is None:
        q_wish = np.full(system.packing.n_grains, 0.5)
    floor = floor_fraction * max(end_grain_slack(system), 0.0)
    return qmap.forces(qmap.constructed(q_wish, floor, mirror or system.packing.right_wall == "piston"))


def _lateral_variables(system: ForceSystem) -> np.ndarray:
    """bool per variable: the row laterals and the right-wall reactions."""
    pk = system.packing
    lateral = np.zeros(system.n_vars, bool)
    lateral[pk.contact_of_slot[pk.contact_of_slot[:, 3] >= 0, 3]] = True
    lateral[system.n_contacts:system.n_contacts + system.n_wall] = True
    return lateral


def decide(system: ForceSystem) -> Verdict | None:
    """Feasibility without an LP, or None where only the LP can tell. With friction, a
    frictionless state is a state (t = 0), so what is feasible without friction is feasible
    with it; the rest (friction may balance what normal forces alone cannot) goes to the LP."""
    if system.mu:
        verdict = decide(system.frictionless)
        return Verdict(True, f"frictionless {verdict.how}") if verdict is not None and verdict.feasible else None
    if _end_grains_fail(system):
        return Verdict(False, "end grains", _infeasibility_reason(system))
    if in_qmodel_regime(system):
        return Verdict(True, "q-model regime")
    f = constructed_state(system)
    if f[_lateral_variables(system)].min() >= 0.0:
        return Verdict(True, "constructed state")
    return None


def _cached(cache: Path | None, system: ForceSystem) -> Verdict | None:
    if cache is None:
        return None
    try:
        entry = json.loads((cache / f"{_cache_key(system)}.json").read_text())
        return Verdict(bool(entry["feasible"]), "linear program", str(entry.get("reason", "")))
    except (OSError, ValueError, KeyError):
        return None


def _cache_key(system: ForceSystem) -> str:
    pk, ld = system.packing, system.loads
    return (f"N{pk.N}_P{pk.P}_p1-{ld.p1!r}_p2-{ld.p2!r}_F{ld.F!r}_{pk.right_wall}"
            + (f"_mu{system.mu!r}" if system.mu else ""))


def _store(cache: Path | None, system: ForceSystem, verdict: Verdict) -> None:
    if cache is None:
        return
    cache.mkdir(parents=True, exist_ok=True)
    path = cache / f"{_cache_key(system)}.json"
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps({"feasible": verdict.feasible, "reason": verdict.reason, "case": describe_case(system)}))
    os.replace(tmp, path)


def feasibility(system: ForceSystem, cache: Path | None = None, lp_seconds: float = LP_SECONDS) -> Verdict:
    """Decide feasibility: by `decide`, else from the cache, else by one plain LP (stored in
    the cache). InfeasibleCase if the LP cannot finish within lp_seconds."""
    verdict = decide(system) or _cached(cache, system)
    if verdict is not None:
        return verdict
    res = _lp(np.zeros(system.n_vars), system.A.tocsc(), in_units(system).b, (0, None),
              options={"time_limit": float(lp_seconds)})
    if res.status not in (0, 2):
        raise InfeasibleCase(f"{describe_case(system)}: feasibility is undecided (no state could be constructed, "
                             f"and the linear program stopped after {lp_seconds:g} s: {res.message})")
    verdict = Verdict(res.status == 0, "linear program", "" if res.status == 0 else _infeasibility_reason(system))
    _store(cache, system, verdict)
    return verdict


def check_feasible(system: ForceSystem, cache: Path | None = None) -> Verdict:
    """Whether some state balances the loads; milliseconds for most cases (`decide`).

    Parameters
    ----------
    system : ForceSystem
    cache : Path, optional
        Where LP verdicts are kept between runs.

    Returns
    -------
    Verdict
        Feasible, and how that was decided.

    Raises
    ------
    InfeasibleCase
        Naming the case and why.
    """
    verdict = feasibility(system, cache)
    if not verdict.feasible:
        raise InfeasibleCase(f"{describe_case(system)} is infeasible: {verdict.reason}")
    return verdict


def constructed_hull(system: ForceSystem) -> Hull | None:
    """The hull from the constructed state, where that state is a relative-interior point:
    every lateral and wall reaction > 0, and every other force > 0 unless its grain carries
    nothing (an unreached grain: zero in every state). None otherwise.
    With friction: where the frictionless constructed state has every force > 0 (under
    pressure), its embedding (t = 0, a = c = n/2) has every variable > 0, so it is an interior
    point of the frictional polytope and nothing is forced to zero. Elsewhere None: friction
    can carry load where normal forces cannot, and the LP finds where."""
    if system.mu:
        frictionless = constructed_hull(system.frictionless)
        if frictionless is None or not frictionless.positive.all():
            return None
        f = system.embed(frictionless.interior)
        return Hull(system, np.ones(system.n_vars, bool), f, float(f.min()))
    if end_grain_slack(system) <= 0:
        return None
    f = constructed_state(system)
    pk = system.packing
    carried = system.W(f) > 0
    # the forces that may be zero: the diagonals below, and the floor under, grains that carry nothing
    may_vanish = np.zeros(system.n_vars, bool)
    above_floor = pk.layer_of < pk.N
    for slot in (4, 5):
        has = above_floor & ~carried & (pk.contact_of_slot[:, slot] >= 0)
        may_vanish[pk.contact_of_slot[has, slot]] = True
    bottom = ~above_floor & ~carried
    may_vanish[system.floor_var(0) + pk.column_of[bottom]] = True
    if f[~may_vanish].min() <= 0.0:
        return None
    positive = f > 0
    return Hull(system, positive, f, float(f[positive].min()))


def _hinged_rows(system: ForceSystem, carried: np.ndarray, kappa: float) -> np.ndarray | None:
    """(3 n_grains,) the virtual motion of `light_cone_hull` as a vector on A's rows: the
    grains that carry nothing, row by row, turn rigidly about the horizontal contact where
    their row meets the carried block, lifting their far ends; layer i turns at rate kappa^i.
    Rows y = (v_x, v_y, -omega/2) per grain: the torque row sums t, and the torque is -t/2.
    None where some layer's carried grains are not one block."""
    pk = system.packing
    y = np.zeros((pk.n_grains, 3))
    for i in range(pk.N + 1):
        grains = np.arange(pk.row_start[i], pk.row_start[i + 1])
        block = np.flatnonzero(carried[grains])
        if block.size == 0 or block[-1] - block[0] + 1 != block.size:
            return None
        rate = kappa ** i
        for outside, hinge, turn in ((grains[:block[0]], pk.X[grains[block[0]]] - 0.5, -1.0),
                                     (grains[block[-1] + 1:], pk.X[grains[block[-1]]] + 0.5, 1.0)):
            y[outside, 1] = rate * np.abs(pk.X[outside] - hinge)
            y[outside, 2] = -turn * rate / 2
    return y.ravel()


def light_cone_holds(mu: float) -> bool:
    """Whether, at p2 = 0, the grains outside the load's downward triangle carry nothing: without
    friction and below tan 30 degrees (docs/model.md, "The light cone survives friction below
    tan 30 degrees"). From there the top row carries load sideways."""
    return mu < 1 / SQRT3


def carries_load_sideways(mu: float, p2: float) -> bool:
    """Whether the top row carries load sideways: at p2 = 0 with friction from tan 30 degrees,
    where only linear programs find the hull (minutes from N = 20: `cost.LP_HULL_SETUP_SECONDS`)."""
    return bool(mu) and p2 == 0 and not light_cone_holds(mu)


def light_cone_hull(system: ForceSystem) -> Hull | None:
    """With friction mu < tan 30 degrees and p2 = 0: the frictionless hull, proven without an LP.

    The grains outside the load's downward triangle carry nothing without friction. With
    friction they carry nothing either while mu < 1/sqrt3 (docs/model.md, "The light cone
    survives friction below tan 30 degrees"). The proof is a virtual motion y (`_hinged_rows`)
    under which no contact closes and the loads do no work: w = A^T y >= 0 and y . b = 0, so
    every state has w . f = 0, and each variable with w > 0 is zero in every state. Those are
    exactly the variables outside the frictionless support, and the embedded frictionless
    interior point (t = 0) has every other one > 0. This is checked here, variable by variable,
    relative to the size of the motion at that variable (kappa^i spans many decades). None
    where the check fails or does not apply; the LP decides there.

    Why not the LP: HiGHS fails on it from N = 12 at mu = 0.45. The motion must slow by a
    factor kappa < 1 - 4 mu / (sqrt3 + mu) per layer (0.10 at mu = 0.5), so it spans kappa^N,
    1e-20 at N = 20, and the failures' onsets fit an LP dual that must do the same."""
    mu, ld = system.mu, system.loads
    if not mu or ld.p2 != 0 or not light_cone_holds(mu):
        return None
    frictionless, carried, positive = light_cone_support(system)
    kappa_max = 1.0 - 4.0 * mu / (SQRT3 + mu)
    motions = [_hinged_rows(system, carried, kappa) for kappa in (0.5 * kappa_max, 0.1 * kappa_max)]
    if motions[0] is None or not proves_zero(system, motions, positive):
        return None
    interior = system.embed(frictionless.interior)
    return Hull(system, positive, interior, float(interior[positive].min()))


def light_cone_support(system: ForceSystem) -> tuple[Hull, np.ndarray, np.ndarray]:
    """What friction would keep from the frictionless packing: its hull, the grains it
    carries (n_grains,) bool, and its support embedded in the frictional variables
    (n_vars,) bool, both cone edges of every contact that can carry force."""
    frictionless = analyse(system.frictionless)
    carried = system.frictionless.W(frictionless.interior) > 0
    positive = np.asarray(system.embedding @ frictionless.positive.astype(float)).ravel() > 0
    return frictionless, carried, positive


def proves_zero(system: ForceSystem, motions: list[np.ndarray], positive: np.ndarray) -> bool:
    """Whether one of the virtual motions (vectors y on A's rows) proves every variable outside
    `positive` zero in every state: the loads do no work on it (y . b = 0), and the work
    w = A^T y of each variable is > 0 outside `positive` and 0 on it (a variable with w < 0
    would close a contact). Each test is relative to the size of y at that variable."""
    A = system.A.tocsc()
    A_abs = abs(A)
    for y in motions:
        work = A.T @ y
        size = A_abs.T @ np.abs(y)
        load_work = abs(float(y @ system.b))
        if (load_work <= 1e-12 * float(np.abs(y) @ np.abs(system.b))
                and np.all(np.abs(work[positive]) <= 1e-9 * size[positive])
                and np.all(work[~positive] >= 1e-6 * size[~positive])
                and np.all(size[~positive] > 0)):
            return True
    return False


def analyse(system: ForceSystem, tol: float = 1e-9) -> Hull:
    """The polytope of a case: feasibility, the forced-zero forces and a relative-interior point.

    The constructed state where it is one (`constructed_hull`, milliseconds), the frictionless
    hull where friction provably adds nothing (`light_cone_hull`), else two LPs; all in the
    loads' unit (`in_units`), so a scaled copy of a case gives the scaled hull.

    Parameters
    ----------
    system : ForceSystem
    tol : float
        The LPs' tolerance, relative to the loads' unit.

    Returns
    -------
    Hull
        Which forces can be positive, an interior point, and its margin (its smallest positive force).

    Raises
    ------
    InfeasibleCase
        Where no non-negative state balances the loads; the message names the case.
    """
    unit = system.loads.unit
    if unit != 1.0:  # solved in the loads' unit, then scaled back: exact, a power of two
        scaled = in_units(system)
        try:
            hull = _analyse(scaled, tol, describe_case(system))
        except InfeasibleCase as err:  # named, and its numbers given, by the loads as given
            text = str(err).replace(describe_case(scaled), describe_case(system), 1)
            raise InfeasibleCase(text.replace(_infeasibility_reason(scaled), _infeasibility_reason(system))) from None
        return Hull(system, hull.positive, hull.interior * unit, hull.margin * unit)
    return _analyse(system, tol, describe_case(system))


def _analyse(system: ForceSystem, tol: float, label: str) -> Hull:
    """`analyse` in the loads' unit; `label` names the case as given, for the log."""
    hull = constructed_hull(system)
    if hull is None:
        hull = light_cone_hull(system)
    if hull is not None:
        return hull
    if not carries_load_sideways(system.mu, system.loads.p2):
        return analyse_lp(system, tol)
    # said before they start, since they take minutes from N = 20
    log.info("%s: the hull by linear programming (%d variables)", label, system.n_vars)
    started = time.process_time()
    hull = analyse_lp(system, tol)
    log.info("%s: hull solved in %.1f CPU s; %d of %d forces can be positive", label,
             time.process_time() - started, hull.n_free, system.n_vars)
    return hull


def analyse_lp(system: ForceSystem, tol: float = 1e-9) -> Hull:
    """`analyse` by linear programming: the forced-zero forces, and the point that maximises
    the smallest positive force."""
    A, b = system.A.tocsc(), system.b
    n = system.n_vars
    scale = _scale(system)
    # One homogenised LP finds every force that can be positive (Freund, Roundy & Todd 1985):
    # A f = lam b, lam >= 1, 0 <= t <= 1, t <= f, maximise sum t. Scaled solutions add, so
    # t_k = 1 at the optimum for every force that is positive in some state.
    I = sp.identity(n, format="csc")
    c = np.concatenate([np.zeros(n + 1), -np.ones(n)])
    A_eq = sp.hstack([A, sp.csc_matrix(-b.reshape(-1, 1)), sp.csc_matrix((A.shape[0], n))])
    A_ub = sp.hstack([-I, sp.csc_matrix((n, 1)), I])
    res = _lp(c, A_eq, np.zeros(A.shape[0]), [(0, None)] * n + [(1, None)] + [(0, 1)] * n,
              A_ub=A_ub, b_ub=np.zeros(n))
    if res.status == 2:
        raise InfeasibleCase(f"{describe_case(system)} is infeasible: {_infeasibility_reason(system)}")
    if res.status != 0:
        hint = (" (HiGHS can fail on frictional systems just above mu = 1/sqrt3, where a certificate "
                "spans many decades; docs/model.md, friction)") if system.mu else ""
        raise InfeasibleCase(f"{describe_case(system)}: the feasibility linear program failed ({res.message}){hint}")
    positive = res.x[n + 1:] > 0.5
    certified = np.clip(res.x[:n], 0, None) / res.x[n]   # a state: A f = b, every positive force >= 1/lam

    # Chebyshev-like centre: maximise the smallest positive force.
    pos = np.flatnonzero(positive)
    k = pos.size
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = sp.hstack([A, sp.csc_matrix((A.shape[0], 1))])
    A_ub = sp.hstack([-sp.csc_matrix((np.ones(k), (np.arange(k), pos)), shape=(k, n)),
                      sp.csc_matrix(np.ones((k, 1)))])
    bounds = [(0, None) if p else (0, 0) for p in positive] + [(0, scale)]
    res = _lp(c, A_eq, b, bounds, A_ub=A_ub, b_ub=np.zeros(k))
    interior = np.clip(res.x[:n], 0, None) if res.status == 0 else certified
    margin = float(res.x[-1]) if res.status == 0 and k else 0.0
    if k and not margin > tol * scale:
        # Some forces can be positive only far below the loads (with friction above tan 30 degrees
        # at p2 = 0, the load the top row carries sideways decays geometrically, to a few 1e-8 of
        # the loads at N = 20), below HiGHS's feasibility tolerance (1e-7): the centre's smallest
        # force comes out 0. Halfway to the first LP's state keeps every one of them positive.
        interior = 0.5 * (interior + certified)   # certified itself where the centre LP failed
        margin = float(interior[positive].min())
        if not margin > 0:
            raise InfeasibleCase(f"{describe_case(system)} is infeasible: its polytope has no interior")
    interior[~positive] = 0.0
    return Hull(system, positive, interior, margin)


def dispersed_point(hull: Hull, rng: np.random.Generator, reach: float = 0.9) -> np.ndarray:
    """A random state far from the centre, for a chain's start: a state built in
    q-coordinates from random wishes q ~ U(0, 1) (`constructed_state`; mirror-symmetric for the
    piston wall), moved from the hull's interior point toward it by `reach` of the way, or of
    the way to the polytope's boundary where the built state has a negative force. Every
    positive force stays >= (1 - reach) of its value at the interior point. Exact (a convex
    combination of two balanced states), reproducible, and no LP."""
    system = hull.system
    centre = hull.interior
    built = constructed_state(system, rng.uniform(0.0, 1.0, system.packing.n_grains), mirror=False)
    built[~hull.positive] = 0.0
    step = built - centre
    shrinking = hull.positive & (step < 0)
    t = min(1.0, float((centre[shrinking] / -step[shrinking]).min())) if shrinking.any() else 1.0
    return centre + reach * t * step
