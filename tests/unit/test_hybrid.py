"""Hybrid reduced-order simulator: phase dynamics, located events, energy bookkeeping, falls, stepping."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sim.hybrid import PHASES, HybridSimulator, kernel
from wbc_modes.control import ContactStateMachine, ModeController
from wbc_modes.errors import EnergyOutOfRangeError, ParameterError, SimulationError
from wbc_modes.planning import GaitPlanner


@pytest.fixture(scope="module")
def planner(model, swing_manifold) -> GaitPlanner:
    return GaitPlanner(model, swing_manifold)


@pytest.fixture(scope="module")
def plan(planner):
    return planner.touchdown(14.0, 1)


def _sim(model, swing_manifold, planner, energy=14.0, direction=1, **kw) -> HybridSimulator:
    ctl = ModeController(model, swing_manifold, energy)
    return HybridSimulator(model, planner, ctl, energy, direction, **kw)


def _intervals(H, phase):
    """Index ranges of consecutive history rows in ``phase``."""
    sel = H["phase"] == phase
    out, start = [], None
    for i, s in enumerate(sel):
        if s and start is None:
            start = i
        if not s and start is not None:
            out.append((start, i))
            start = None
    if start is not None:
        out.append((start, len(sel)))
    return out


def test_kernel_matches_the_model_and_the_mode_controller(model, swing_manifold, plan):
    """The compiled right-hand side (sim/hybrid/kernel.py) against ReducedModel (eqs. 5-9) and ModeController
    (eqs. 16-18) at random states, in every contact mode."""
    ctl = ModeController(model, swing_manifold, 14.0)
    par = kernel.pack(model, ctl)
    out = np.empty(kernel.N_OUT)
    o = kernel.OUT
    rng = np.random.default_rng(0)
    a = model.params.a
    for _ in range(20):
        q = np.array([rng.uniform(-0.1, 0.1), rng.uniform(0.14, 0.22), rng.uniform(-0.3, 0.3)])
        v = rng.normal(size=3)
        pinned = np.array([[q[0] - a + rng.uniform(-0.1, 0.1), 0.0], [q[0] + a + rng.uniform(-0.1, 0.1), 0.0]])
        for contact, stance in (((1, 1), True), ((1, 1), False), ((1, 0), False), ((0, 1), False), ((0, 0), False)):
            c = np.array(contact, dtype=bool)
            kernel.set_mode(par, c, stance, pinned, plan.p_atk, 14.0)
            assert kernel.evaluate(np.concatenate([q, v]), par, out)
            hips = np.array([[q[0] - a * np.cos(q[2]), q[1] - a * np.sin(q[2])],
                             [q[0] + a * np.cos(q[2]), q[1] + a * np.sin(q[2])]])
            air = hips + np.stack([plan.p_atk[1::2] * np.sin(plan.p_atk[0::2]),
                                   -plan.p_atk[1::2] * np.cos(plan.p_atk[0::2])], axis=-1)
            feet = np.where(c[:, None], pinned, air)
            np.testing.assert_allclose(out[o["feet"]], feet.ravel(), atol=1e-14)
            p = model.h(q, feet)
            np.testing.assert_allclose(out[o["p"]], p, atol=1e-13)
            np.testing.assert_allclose(out[o["f_k"]], model.spring_forces_p(p), atol=1e-9)
            u = ctl(q, v, feet).u_p if stance else np.zeros(4)
            np.testing.assert_allclose(out[o["u_p"]], u, rtol=1e-9, atol=1e-9)
            gen = (model.spring_forces_p(p) + u) * np.repeat(c, 2)
            grf = model.grf(q, gen - model.spring_forces_p(p), feet) * np.repeat(c, 2)
            np.testing.assert_allclose(out[o["grf"]], grf, rtol=1e-9, atol=1e-9)
            acc = (model.H(q, feet).T @ gen - model.gravity_force) @ model.M_b_inv if c.any() else model.accel_flight()
            np.testing.assert_allclose(out[o["acc"]], acc, rtol=1e-9, atol=1e-9)
            if c.all():
                np.testing.assert_allclose(out[o["acc"]], model.accel_double_support(q, u, feet), rtol=1e-9, atol=1e-9)
            assert out[o["energy"]] == pytest.approx(float(model.energy(q, v, feet)), rel=1e-13)


def test_nominal_gait_is_reproduced(model, swing_manifold, planner, plan):
    """Started on the planned touch-down, the closed loop follows the planned periodic gait with u_p ≈ 0."""
    sim = _sim(model, swing_manifold, planner)
    sim.reset(plan.x_b, plan.xdot_b, start="stance", feet=model.default_feet)
    assert sim.run(2 * plan.period + 0.05, 1e-3)
    takeoffs = [e for e in sim.events if e.kind == "takeoff"]
    assert takeoffs[0].t == pytest.approx(plan.t_stance, abs=2e-5)
    assert takeoffs[0].detail.startswith("stretch")
    np.testing.assert_allclose(takeoffs[0].x_b, plan.x_b_takeoff, atol=1e-5)
    np.testing.assert_allclose(takeoffs[0].xdot_b, plan.xdot_b_takeoff, atol=1e-3)
    tds = sim.touchdowns
    assert len(tds) == 2
    assert tds[0].t - takeoffs[0].t == pytest.approx(plan.t_flight, abs=1e-4)
    assert tds[1].x_b[0] - tds[0].x_b[0] == pytest.approx(plan.stride, rel=1e-3)
    assert tds[1].t - tds[0].t == pytest.approx(plan.period, rel=1e-3)
    for td in tds:
        assert td.energy == pytest.approx(14.0, rel=1e-4)
        assert abs(td.x_b[2]) < 1e-9
    H = sim.history.arrays()
    st = H["phase"] == "stance"
    ratio = np.linalg.norm(H["u_p"][st], axis=1) / np.linalg.norm(H["f_k"][st], axis=1)
    assert ratio.max() < 0.01
    # both feet touch down together and land where the legs at p_atk put them
    kinds = [(e.kind, e.leg) for e in sim.events if e.kind == "foot-touchdown"]
    assert {k[1] for k in kinds} == {"hind", "front"}
    feet = H["feet"][-1]
    assert feet[1, 0] - feet[0, 0] == pytest.approx(2 * model.params.a, abs=1e-9)


def test_flight_is_ballistic_and_touchdown_is_located(model, swing_manifold, planner, plan):
    sim = _sim(model, swing_manifold, planner)
    x0 = np.array([0.0, plan.x_b[1] + 0.05, 0.0])
    v0 = np.array([1.0, 0.3, 0.0])
    sim.reset(x0, v0, start="flight")
    e0 = sim.instant().energy
    assert e0 == pytest.approx(float(model.flight_energy(x0, v0) + model.potential_p(plan.p_atk)), rel=1e-12)
    sim.run(0.5, 2e-3)
    td = sim.touchdowns[0]
    g = model.params.g
    # the touch-down happens when the feet at p_atk reach the ground: z = z_TD of the plan (φ = 0)
    assert td.x_b[1] == pytest.approx(plan.x_b[1], abs=1e-10)
    t_td = (v0[1] + np.sqrt(v0[1] ** 2 + 2 * g * (x0[1] - plan.x_b[1]))) / g
    assert td.t == pytest.approx(t_td, abs=1e-9)
    assert td.x_b[0] == pytest.approx(x0[0] + v0[0] * t_td, abs=1e-9)
    assert td.xdot_b[1] == pytest.approx(v0[1] - g * t_td, abs=1e-9)
    # energy is continuous across the touch-down (the legs land at exactly p_atk)
    assert td.energy == pytest.approx(e0, abs=1e-9)
    H = sim.history.arrays()
    pre = H["t"] <= td.t
    np.testing.assert_allclose(H["energy"][pre], e0, atol=1e-9)
    assert np.all(H["grf"][pre & (H["phase"] == "flight")] == 0.0)
    assert np.all(H["u_p"][H["phase"] != "stance"] == 0.0)


def test_single_support_dynamics(model, swing_manifold, planner, plan):
    """Pitched landing: the hind foot lands first; the trunk then rides the passive hind leg alone.
    The single-support phase conserves energy and matches an independent integration of
    M ẍ = -∇(U_hind + m g z) (finite-difference gradient of the one-leg potential)."""
    sim = _sim(model, swing_manifold, planner)
    y = plan.x_b_takeoff.copy()
    y[1] += 0.03
    y[2] = 0.08
    sim.reset(y, np.array([1.0, 0.0, 0.0]), start="flight")
    sim.run(0.2, 1e-3)
    ev = sim.events
    i_h = next(i for i, e in enumerate(ev) if e.kind == "foot-touchdown")
    assert ev[i_h].leg == "hind" and ev[i_h].phase == "single-hind"
    i_f = next(i for i, e in enumerate(ev) if i > i_h and e.kind == "foot-touchdown")
    assert ev[i_f].leg == "front" and ev[i_f].t > ev[i_h].t + 0.01
    H = sim.history.arrays()
    (a, b), *_ = _intervals(H, "single-hind")
    assert np.ptp(H["energy"][a:b]) < 1e-8
    assert np.all(H["grf"][a:b, 2:] == 0.0) and np.all(H["grf"][a + 1 : b, 1] > 0.0)

    foot = H["feet"][a, 0].copy()
    m, g = model.params.m, model.params.g

    def U(q):
        p = model.h(q, np.array([foot, [0.0, 0.0]]))
        return 0.5 * model.params.k_alpha * p[0] ** 2 + 0.5 * model.params.k_r * (p[1] - model.params.r0) ** 2 + m * g * q[1]

    def rhs(_t, s):
        q = s[:3]
        grad = np.array([(U(q + d) - U(q - d)) / 2e-6 for d in np.eye(3) * 1e-6])
        return np.concatenate([s[3:], -grad @ model.M_b_inv])

    s0 = np.concatenate([ev[i_h].x_b, ev[i_h].xdot_b])
    T = ev[i_f].t - ev[i_h].t
    ref = solve_ivp(rhs, (0.0, T), s0, method="DOP853", rtol=1e-11, atol=1e-12).y[:, -1]
    np.testing.assert_allclose(ref[:3], ev[i_f].x_b, atol=1e-7)
    np.testing.assert_allclose(ref[3:], ev[i_f].xdot_b, atol=1e-6)


def test_passive_double_support_conserves_energy(model, swing_manifold, planner, plan):
    """With the state machine never declaring touch-down (huge dwell), double support is passive."""
    sm = ContactStateMachine([("hind", "front")], force_threshold=1.0, dwell_time=100.0)
    sim = _sim(model, swing_manifold, planner, state_machine=sm)
    sim.reset(plan.x_b, plan.xdot_b, start="double", feet=model.default_feet)
    sim.run(0.3, 1e-3)
    H = sim.history.arrays()
    (a, b), *_ = _intervals(H, "double")
    assert b - a > 50
    assert np.ptp(H["energy"][a:b]) < 1e-8
    # the passive legs lift off by themselves when stretched past r_atk (the flight controller retracts them)
    lifts = [e for e in sim.events if e.kind == "foot-liftoff"]
    assert lifts and lifts[0].detail in ("stretch", "force")


def test_incremental_stepping_is_exact(model, swing_manifold, planner):
    a = _sim(model, swing_manifold, planner)
    b = _sim(model, swing_manifold, planner)
    for s in (a, b):
        s.reset(np.array([0.0, 0.15, 0.2]), np.array([1.0, 0.0, 0.0]))
    a.run(0.6, 1e-3)
    b.run(0.6, 7e-3)
    np.testing.assert_allclose(a.state, b.state, atol=1e-8)
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    np.testing.assert_allclose([e.t for e in a.events], [e.t for e in b.events], atol=1e-9)
    assert set(a.history.arrays()["phase"]) <= set(PHASES)


def test_energy_switch_is_applied(model, swing_manifold, planner):
    sim = _sim(model, swing_manifold, planner, energy=12.0)
    sim.schedule_energy(0.3, 14.0)
    sim.reset(np.array([0.0, 0.15, 0.2]), np.array([1.0, 0.0, 0.0]))
    sim.run(0.6, 2e-3)
    ev = [e for e in sim.events if e.kind == "energy-target"]
    assert len(ev) == 1 and ev[0].t == pytest.approx(0.3) and sim.controller.energy_target == 14.0
    H = sim.history.arrays()
    assert np.all(H["energy_target"][H["t"] < 0.3] == 12.0) and np.all(H["energy_target"][H["t"] > 0.3] == 14.0)
    with pytest.raises(EnergyOutOfRangeError):
        sim.schedule_energy(1.0, 40.0)


def test_falls_are_recorded_not_raised(model, swing_manifold, planner):
    sim = _sim(model, swing_manifold, planner)
    sim.reset(np.array([0.0, 0.25, 0.0]), np.array([0.0, -5.0, 0.0]), start="flight")
    assert sim.run(1.0) is False
    assert sim.fell and sim.fall_reason == "trunk_low" and sim.t < 0.2
    assert sim.events[-1].kind == "fall"
    t_fall = sim.t
    assert sim.advance_to(2.0) is False and sim.t == t_fall

    sim = _sim(model, swing_manifold, planner)
    sim.reset(np.array([0.0, 0.3, 0.3]), np.array([0.0, 0.0, 3.0]), start="flight")
    assert sim.run(1.0) is False and sim.fall_reason == "pitch"

    sim = _sim(model, swing_manifold, planner, pitch_max=0.1)
    sim.reset(np.array([0.0, 0.15, 0.2]), np.array([1.0, 0.0, 0.0]))
    assert sim.fell and sim.fall_reason == "pitch"


def test_validation(model, swing_manifold, planner):
    with pytest.raises(ParameterError, match="z_min"):
        _sim(model, swing_manifold, planner, z_min=-1.0)
    with pytest.raises(ParameterError, match="min_short_ratio"):
        _sim(model, swing_manifold, planner, min_short_ratio=1.5)
    with pytest.raises(ParameterError, match="direction"):
        _sim(model, swing_manifold, planner, direction=0)
    sim = _sim(model, swing_manifold, planner)
    with pytest.raises(SimulationError):
        sim.advance_to(0.1)
    with pytest.raises(ParameterError):
        sim.reset(np.zeros(2), np.zeros(3))
    with pytest.raises(ParameterError, match="under the ground"):
        sim.reset(np.array([0.0, 0.1, 0.0]), np.zeros(3), start="flight")
