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
