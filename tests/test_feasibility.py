"""Feasibility, the forced-zero forces and the relative interior."""
import numpy as np
import pytest

from hexresponse.case import Case, CaseError
from hexresponse.feasibility import InfeasibleCase, analyse


def test_unloaded_grains_are_forced_to_zero_when_p2_is_zero():
    case = Case.build(4, 2.0, 0.0, 1.0)
    hull = analyse(case.system)
    W = case.system.W(hull.interior)
    pk = case.packing
    inside = np.abs(pk.X - pk.X0) <= pk.layer_of / 2 + 1e-9
    assert np.all(W[inside] > 0)
    assert np.all(W[~inside] == 0)
    assert hull.margin > 0


@pytest.mark.parametrize("kwargs,reason", [
    (dict(N=3, p1=0.0, p2=1.0, F=1.0), "end grains of the top row"),
    (dict(N=2, P=3, p1=0.1, p2=0.0, F=10.0), "too large"),
    (dict(N=2, P=3, p1=0.1, p2=0.0, F=10.0, right_wall="piston"), "too large"),
])
def test_infeasible_case_names_itself(kwargs, reason):
    case = Case.build(**kwargs)
    with pytest.raises(InfeasibleCase) as err:
        analyse(case.system)
    message = str(err.value)
    for token in (f"N={case.N}", f"P={case.P}", f"p1={case.p1:g}", f"p2={case.p2:g}", f"F={case.F:g}", case.right_wall):
        assert token in message
    assert reason in message


@pytest.mark.parametrize("kwargs,problem", [
    (dict(N=3, P=6, p1=1.0, p2=0.0, F=1.0), "P must be odd"),
    (dict(N=0, p1=1.0, p2=0.0, F=1.0), "N must be >= 1"),
    (dict(N=3, p1=-1.0, p2=0.0, F=1.0), "pressures must be >= 0"),
    (dict(N=3, p1=1.0, p2=0.0, F=0.0), "F must be > 0"),
    (dict(N="3", p1=1.0, p2=0.0, F=1.0), "N must be an integer"),
    (dict(N=3, p1=1.0, p2=0.0, F=1.0, right_wall="soft"), "right_wall"),
])
def test_invalid_case_is_refused(kwargs, problem):
    with pytest.raises(CaseError, match=problem):
        Case.build(**kwargs)


# --- deciding without an LP ------------------------------------------------------------
def _random_cases(n, seed):
    """Small cases across both walls, both sides of every closed-form bound, and narrow packings."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        N = int(rng.integers(1, 8))
        P = max(3, 2 * N + 1 + 2 * int(rng.integers(-N, 3)))
        yield Case.build(N, float(rng.choice([0.2, 0.5, 1, 2, 3])), float(rng.choice([0, 0, 0.5, 1, 2])),
                         float(rng.choice([0.5, 1, 3, 5, 10, 20])), P=P,
                         right_wall=str(rng.choice(["rigid", "piston"])))


def _lp_feasible(system):
    from scipy.optimize import linprog
    res = linprog(np.zeros(system.n_vars), A_eq=system.A.tocsc(), b_eq=system.b, bounds=(0, None), method="highs")
    return res.status == 0


def test_closed_forms_and_constructed_states_agree_with_the_lp():
    from hexresponse.feasibility import decide
    seen = {}
    for case in _random_cases(160, seed=5):
        verdict = decide(case.system)
        lp = _lp_feasible(case.system)
        if verdict is not None:
            assert verdict.feasible == lp, (case.describe(), verdict)
        key = (verdict.how if verdict else "needs the LP", lp)
        seen[key] = seen.get(key, 0) + 1
    # every route is exercised, on feasible and infeasible cases alike
    assert seen.get(("end grains", False), 0) >= 10
    assert seen.get(("q-model regime", True), 0) >= 3
    assert seen.get(("constructed state", True), 0) >= 30
    assert seen.get(("needs the LP", False), 0) >= 5


def test_constructed_hull_is_the_lps_relative_interior():
    from hexresponse.feasibility import analyse_lp, constructed_hull
    checked = 0
    for case in _random_cases(120, seed=11):
        hull = constructed_hull(case.system)
        if hull is None:
            continue
        reference = analyse_lp(case.system)
        assert np.array_equal(hull.positive, reference.positive), case.describe()
        assert hull.interior[hull.positive].min() > 0 and np.all(hull.interior[~hull.positive] == 0)
        assert np.abs(case.system.A @ hull.interior - case.system.b).max() < 1e-12 * max(case.p1, case.p2, case.F)
        checked += 1
    assert checked >= 30


@pytest.mark.parametrize("N,p1,p2,F,wall", [
    (20, 2, 0, 1, "rigid"), (40, 1, 1, 5, "rigid"), (40, 1, 1, 15, "rigid"), (80, 1, 1, 10, "rigid"),
    (160, 1, 1, 10, "rigid"), (80, 2, 0, 1, "rigid"), (60, 1, 0, 3, "piston"), (60, 1, 1, 10, "piston"),
])
def test_grid_sized_cases_need_no_lp(N, p1, p2, F, wall):
    from hexresponse.feasibility import constructed_hull, decide
    for case in (Case.build(N, p1, p2, F, right_wall=wall), Case.build(N, p1, p2, 0.0, right_wall=wall,
                                                                          allow_zero_overload=True)):
        if case.F == 0 and case.p2 == 0:
            continue
        assert decide(case.system).feasible
        assert constructed_hull(case.system) is not None


def test_an_lp_verdict_is_cached(tmp_path, monkeypatch):
    import scipy.optimize

    from hexresponse import feasibility
    case = Case.build(2, 0.1, 0.0, 10.0, P=3)  # infeasible, and no closed form says so
    assert feasibility.decide(case.system) is None
    calls = []
    real = scipy.optimize.linprog  # feasibility imports it from there when an LP runs
    monkeypatch.setattr(scipy.optimize, "linprog", lambda *a, **k: calls.append(1) or real(*a, **k))
    for _ in range(2):
        with pytest.raises(InfeasibleCase, match="too large"):
            feasibility.check_feasible(case.system, tmp_path)
    assert len(calls) == 1 and len(list(tmp_path.glob("*.json"))) == 1


def test_a_centre_lp_that_finds_no_margin_falls_back_to_a_certified_state(monkeypatch):
    """Forces that can be positive only far below HiGHS's tolerance (friction above tan 30 degrees
    at p2 = 0, N = 20) leave the max-min LP at 0: the hull still gets a relative-interior point,
    balanced, every positive force > 0. Here the centre LP is made to report no margin."""
    import hexresponse.feasibility as feasibility
    real, calls = feasibility._lp, []

    def no_margin_at_the_centre(c, *args, **kwargs):
        res = real(c, *args, **kwargs)
        calls.append(res)
        if len(calls) == 2:
            res.x[-1] = 0.0
        return res

    monkeypatch.setattr(feasibility, "_lp", no_margin_at_the_centre)
    case = Case.build(3, 2.0, 0.0, 1.0, mu=1.0)   # above tan 30 degrees: the LPs decide
    hull = feasibility.analyse_lp(case.system)
    assert len(calls) == 2 and hull.margin > 0
    assert hull.interior[hull.positive].min() == hull.margin and not hull.interior[~hull.positive].any()
    assert np.abs(case.system.A @ hull.interior - case.system.b).max() <= 1e-7 * max(case.p1, case.F)


def test_only_the_slow_sideways_hull_is_announced_in_the_log(caplog):
    """Above tan 30 degrees at p2 = 0 the hull's LPs take minutes from N = 20, so the setup's log
    names the case (as given, not in the loads' unit) before and after them; elsewhere an LP is
    quick, and a refused case keeps its one-line message."""
    import logging
    with caplog.at_level(logging.INFO, logger="hexresponse.feasibility"):
        analyse(Case.build(4, 2.0, 0.0, 1.0, mu=1.0).system)
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 2 and all("p1=2, p2=0, F=1" in line and "mu=1" in line for line in lines)
    assert "by linear programming" in lines[0] and "hull solved" in lines[1]
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="hexresponse.feasibility"):
        analyse(Case.build(4, 1.0, 1.0, 10.0, mu=1.0).system)
        with pytest.raises(InfeasibleCase):
            analyse(Case.build(3, 0.0, 1.0, 1.0).system)
    assert caplog.records == []
