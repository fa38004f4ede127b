"""GaitPlanner: eq. (15) touch-down on the GRF feasibility boundary, symmetry, timing, Figs. 6–7, errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wbc_modes.errors import (
    EnergyOutOfRangeError,
    InfeasibleGaitError,
    ParameterError,
    PlanningError,
    WbcModesError,
)
from wbc_modes.planning import GaitPlanner, grf_margin


@pytest.fixture(scope="module")
def planner(model, swing_manifold) -> GaitPlanner:
    return GaitPlanner(model, swing_manifold, mu=1.0)


def _integrate(model, y0, t_end):
    def rhs(_t, y):
        return np.concatenate([y[3:], model.accel_double_support(y[:3])])

    return solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-13, dense_output=True).sol


def test_touchdown_lies_on_the_mode_and_on_the_friction_cone(model, swing_manifold, planner):
    plan = planner.touchdown(14.0, direction=+1)
    assert plan.x_b.shape == (3,) and plan.xdot_b.shape == (3,) and plan.p_atk.shape == (4,)
    # moving towards +x, falling, level trunk; U-shaped mode => TD behind the feet midpoint (s_x = -1)
    assert plan.xdot_b[0] > 0.0 and plan.xdot_b[1] < 0.0
    assert plan.x_b[0] < 0.0 and plan.s_x == -1
    assert abs(plan.x_b[2]) < 1e-9 and abs(plan.xdot_b[2]) < 1e-9
    # on the orbit of energy E^d
    assert float(model.energy(plan.x_b, plan.xdot_b)) == pytest.approx(14.0, abs=1e-7)
    # the attack configuration is h(x_b,TD): both legs parallel and equally long on the mode
    np.testing.assert_allclose(plan.p_atk, model.h(plan.x_b), atol=1e-14)
    assert plan.p_atk[0] == pytest.approx(plan.p_atk[2], abs=1e-9)
    assert plan.p_atk[1] == pytest.approx(plan.p_atk[3], abs=1e-12)
    # exactly on the mu = 1 cone, with pushing normal forces
    F = plan.grf_touchdown
    assert np.all(F[1::2] > 0.0)
    assert abs(float(grf_margin(F, 1.0))) < 1e-6
    # infeasible just before the touch-down, feasible just after (feasibility *begins* there)
    y0 = np.concatenate([plan.x_b, plan.xdot_b])
    after = _integrate(model, y0, 0.01)(0.01)
    before = _integrate(model, y0 * np.array([1, 1, 1, -1, -1, -1]), 0.01)(0.01)  # time reversal
    assert float(grf_margin(model.grf(after[:3]), 1.0)) > 0.01
    assert float(grf_margin(model.grf(before[:3]), 1.0)) < -0.01


def test_takeoff_is_the_mirror_image_and_timing_is_consistent(model, planner):
    plan = planner.touchdown(14.0, 1)
    y0 = np.concatenate([plan.x_b, plan.xdot_b])
    y_to = _integrate(model, y0, plan.t_stance)(plan.t_stance)
    np.testing.assert_allclose(y_to[:3], plan.x_b_takeoff, atol=1e-8)
    np.testing.assert_allclose(y_to[3:], plan.xdot_b_takeoff, atol=1e-7)
    assert plan.symmetry_error < 1e-8
    assert abs(float(grf_margin(model.grf(plan.x_b_takeoff), 1.0))) < 1e-6
    # ballistic flight from the take-off returns to the touch-down height with the TD velocity
    g = model.params.g
    assert plan.t_flight == pytest.approx(-2.0 * plan.xdot_b[1] / g, rel=1e-12)
    z_land = plan.x_b_takeoff[1] + plan.xdot_b_takeoff[1] * plan.t_flight - 0.5 * g * plan.t_flight**2
    assert z_land == pytest.approx(plan.x_b[1], abs=1e-12)
    stride = (plan.x_b_takeoff[0] - plan.x_b[0]) + plan.xdot_b[0] * plan.t_flight
    assert plan.stride == pytest.approx(stride, rel=1e-12)
    assert plan.speed == pytest.approx(stride / (plan.t_stance + plan.t_flight), rel=1e-12)
    assert plan.period == pytest.approx(plan.t_stance + plan.t_flight)
    assert plan.velocity == plan.speed > 0.0


def _reference_plans(model, orbit, mu):
    """Eq. (15) by an independent route, both directions: scipy's adaptive DOP853 at rtol 1e-13 (dense output) on
    the model's own right-hand side, the margin sampled at 4000 points per period and its sign changes refined by
    brentq.  ``{direction: (touch-down state, stance time)}``."""
    from scipy.optimize import brentq

    T = float(orbit.period)
    sol = solve_ivp(lambda _t, y: np.concatenate([y[3:], model.accel_double_support(y[:3])]), (0.0, T),
                    orbit.states[0], method="DOP853", rtol=1e-13, atol=1e-15, dense_output=True).sol
    ts = np.linspace(0.0, T, 4001)
    m = grf_margin(model.grf(sol(ts).T[:, :3]), mu)

    def g(t):
        return float(grf_margin(model.grf(sol(t)[:3]), mu))

    out = {}
    for i in range(len(ts) - 1):
        if m[i] < 0.0 <= m[i + 1]:
            t_in = brentq(g, ts[i], ts[i + 1], xtol=1e-15)
            y_in = sol(t_in)
            d = int(np.sign(y_in[3]))
            if y_in[4] < 0.0 and d not in out:
                for j in list(range(i + 1, len(ts) - 1)) + list(range(i)):
                    if m[j] >= 0.0 > m[j + 1]:
                        out[d] = (y_in, (brentq(g, ts[j], ts[j + 1], xtol=1e-15) - t_in) % T)
                        break
    assert set(out) == {1, -1}, "no feasible arc entered while falling in each direction"
    return out


@pytest.mark.parametrize("mu", [1.0, 0.8])
def test_the_planner_matches_an_independent_adaptive_plan(model, swing_manifold, mu):
    """The compiled fixed-step re-integration and its step-wise root finding against scipy's adaptive DOP853 on the
    model's own right-hand side, across the gait range and both directions: the touch-down state and the stance
    time agree to the orbit's accuracy, on the default grid and on the 4× coarser one of a design search."""
    planners = [GaitPlanner(model, swing_manifold, mu=mu, steps_per_radian=spr, cache=False) for spr in (32.0, 8.0)]
    lo, hi = planners[0].gait_energy_range
    for energy in np.linspace(lo + 0.3, hi - 0.1, 3):
        ref = _reference_plans(model, swing_manifold.orbit(float(energy)), mu)
        for planner in planners:
            for d, (y_ref, t_ref) in ref.items():
                plan = planner.touchdown(float(energy), d)
                np.testing.assert_allclose(np.concatenate([plan.x_b, plan.xdot_b]), y_ref, atol=1e-10, rtol=0)
                assert plan.t_stance == pytest.approx(t_ref, abs=1e-11)


@pytest.mark.parametrize("spr", [0.0, -8.0, float("nan"), float("inf"), "x"])
def test_invalid_steps_per_radian(model, swing_manifold, spr):
    with pytest.raises(ParameterError, match="steps_per_radian"):
        GaitPlanner(model, swing_manifold, steps_per_radian=spr)


def test_direction_minus_one_is_the_mirror_gait(planner):
    fwd, bwd = planner.touchdown(14.0, +1), planner.touchdown(14.0, -1)
    mirror = np.array([-1.0, 1.0, -1.0])
    np.testing.assert_allclose(bwd.x_b, mirror * fwd.x_b, atol=1e-9)
    np.testing.assert_allclose(bwd.xdot_b, mirror * fwd.xdot_b, atol=1e-8)
    np.testing.assert_allclose(bwd.p_atk[0::2], -fwd.p_atk[0::2], atol=1e-9)
    np.testing.assert_allclose(bwd.p_atk[1::2], fwd.p_atk[1::2], atol=1e-12)
    assert bwd.speed == pytest.approx(fwd.speed, rel=1e-8)
    assert bwd.velocity == pytest.approx(-fwd.speed, rel=1e-8)
    assert bwd.s_x == +1 and bwd.xdot_b[0] < 0.0


def test_lower_friction_narrows_the_feasible_arc(model, swing_manifold, planner):
    p1 = planner.touchdown(14.0, 1)
    p08 = GaitPlanner(model, swing_manifold, mu=0.8).touchdown(14.0, 1)
    assert abs(p08.x_b[0]) < abs(p1.x_b[0])
    F = p08.grf_touchdown
    assert np.max(np.abs(F[0::2]) / F[1::2]) == pytest.approx(0.8, abs=1e-6)


def test_fig6_polynomial_fits_and_fig7_speed(planner):
    fit = planner.fit(direction=1)
    assert len(fit.energies) >= 40
    assert np.all(fit.x_td < 0.0) and np.all(np.diff(fit.x_td) < 0.0)  # TD further back at higher energy
    assert fit.max_error_x < 1e-4 and fit.max_error_z < 1e-4
    assert len(fit.check_energies) >= 2
    assert fit.check_error_x < 1e-4 and fit.check_error_z < 1e-4
    e = 13.3
    assert float(planner.x_td(e)) == pytest.approx(planner.touchdown(e).x_b[0], abs=1e-4)
    assert float(planner.z_td(e)) == pytest.approx(planner.touchdown(e).x_b[1], abs=1e-4)
    # Fig. 7: the speed increases with energy; the paper's ~0.5 m/s at 10 J and ~1.1 m/s at 14 J (full robot)
    assert np.all(np.diff(fit.speed) > 0.0)
    assert 0.5 < planner.speed(10.0) < 0.8 and 1.1 < planner.speed(14.0) < 1.4
    s = planner.speed(np.array([10.0, 14.0]))
    assert s.shape == (2,) and s[0] == planner.speed(10.0)


def test_energy_for_speed_inverts_speed(planner):
    v = planner.speed(12.5)
    assert planner.energy_for_speed(v) == pytest.approx(12.5, abs=1e-4)
    with pytest.raises(PlanningError, match="outside"):
        planner.energy_for_speed(5.0)
    with pytest.raises(ParameterError):
        planner.energy_for_speed(-1.0)
    with pytest.raises(ParameterError):
        planner.energy_for_speed(float("nan"))


def test_gait_energy_range_and_low_energy_infeasibility(planner):
    lo, hi = planner.gait_energy_range
    assert planner.energy_range[0] < lo < 10.0 and hi == planner.energy_range[1]
    with pytest.raises(InfeasibleGaitError, match="no flight phase"):
        planner.touchdown(lo - 0.05)
    plan = planner.touchdown(lo + 0.05)
    assert plan.t_flight > 0.0


@pytest.mark.parametrize("energy", [5.0, 25.0, float("nan"), float("inf")])
def test_energy_out_of_range(planner, energy):
    with pytest.raises(EnergyOutOfRangeError, match="outside"):
        planner.touchdown(energy)


@pytest.mark.parametrize("direction", [0, 2, 1.5, True, "+1"])
def test_invalid_direction(planner, direction):
    with pytest.raises(ParameterError, match="direction"):
        planner.touchdown(14.0, direction)


@pytest.mark.parametrize("mu", [0.0, -1.0, float("nan"), float("inf"), "x"])
def test_invalid_mu(model, swing_manifold, mu):
    with pytest.raises(ParameterError, match="mu"):
        GaitPlanner(model, swing_manifold, mu=mu)


def test_errors_are_library_errors(planner):
    assert issubclass(InfeasibleGaitError, PlanningError) and issubclass(PlanningError, WbcModesError)
    with pytest.raises(WbcModesError):
        planner.touchdown(30.0)


def test_plans_round_trip_through_the_disk_cache_exactly(model, swing_manifold, tmp_path, monkeypatch):
    """Plans are kept on disk; a loaded plan is the computed one to
    the last bit, a damaged file is planned again, ``cache=False`` writes nothing."""
    from wbc_modes.planning import GaitPlanner

    monkeypatch.setenv("WBC_MODES_CACHE", str(tmp_path))
    fresh = GaitPlanner(model, swing_manifold, mu=0.8).touchdown(12.5, -1)
    files = list((tmp_path / "plans").glob("plan_*.json"))
    assert len(files) == 1
    loaded = GaitPlanner(model, swing_manifold, mu=0.8).touchdown(12.5, -1)
    for name in fresh._fields:
        a, b = getattr(fresh, name), getattr(loaded, name)
        assert type(a) is type(b) and np.array_equal(a, b), name
    files[0].write_text("{not json")
    again = GaitPlanner(model, swing_manifold, mu=0.8).touchdown(12.5, -1)
    assert np.array_equal(again.p_atk, fresh.p_atk)
    GaitPlanner(model, swing_manifold, mu=0.7).touchdown(12.5, -1)  # another μ: another file
    assert len(list((tmp_path / "plans").glob("plan_*.json"))) == 2
    import wbc_modes.planning as planning_module

    monkeypatch.setattr(planning_module, "NUMERICS_VERSION", planning_module.NUMERICS_VERSION + 1)
    GaitPlanner(model, swing_manifold, mu=0.8).touchdown(12.5, -1)  # the manifold's numerics changed: planned again
    assert len(list((tmp_path / "plans").glob("plan_*.json"))) == 3
    off = tmp_path / "off"
    monkeypatch.setenv("WBC_MODES_CACHE", str(off))
    GaitPlanner(model, swing_manifold, mu=0.8, cache=False).touchdown(12.5, -1)
    assert not off.exists()
