import math

import pytest

from wbc_modes import ParameterError, SagittalParams, WbcModesError


def test_paper_values_table_1():
    p = SagittalParams.paper()
    assert (p.m, p.I_b, p.k_alpha, p.k_r, p.a, p.r0) == (4.3, 0.1, 10.0, 650.0, 0.165, 0.21)
    assert p.z_eq == pytest.approx(0.1776, abs=5e-5)  # paper §V-C: 17.76 cm


@pytest.mark.parametrize("field", ["m", "I_b", "k_alpha", "k_r", "a", "r0", "g"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_non_finite_or_non_positive_rejected_with_name_and_value(field, bad):
    kwargs = SagittalParams.paper().as_dict()
    kwargs[field] = bad
    with pytest.raises(ParameterError) as e:
        SagittalParams(**kwargs)
    assert field in str(e.value) and repr(bad) in str(e.value)
    assert isinstance(e.value, WbcModesError)


def test_non_numeric_rejected():
    kwargs = SagittalParams.paper().as_dict()
    kwargs["m"] = "heavy"
    with pytest.raises(ParameterError, match="m must be a real number"):
        SagittalParams(**kwargs)


def test_radial_springs_too_weak_for_any_equilibrium():
    # 2 k_r r0 = 2 * 100 * 0.21 = 42 N < m g = 42.18 N
    with pytest.raises(ParameterError, match=r"no upright equilibrium.*short by 0\.18"):
        SagittalParams(m=4.3, I_b=0.1, k_alpha=10.0, k_r=100.0, a=0.165, r0=0.21)


def test_torsional_springs_too_weak_gives_negative_swing_stiffness():
    # k_alpha must exceed m g z_eq / 2 = 3.749 N m/rad for Table I
    with pytest.raises(ParameterError, match=r"unstable in x.*must exceed m g z_eq / 2 = 3\.74"):
        SagittalParams(m=4.3, I_b=0.1, k_alpha=3.0, k_r=650.0, a=0.165, r0=0.21)
    SagittalParams(m=4.3, I_b=0.1, k_alpha=3.8, k_r=650.0, a=0.165, r0=0.21)  # just stable: accepted


def test_frozen():
    p = SagittalParams.paper()
    with pytest.raises(AttributeError):
        p.m = 5.0  # type: ignore[misc]
