"""The swing reflexes (wbc_modes.control.swing.reflexes) as objects: each rule alone on made-up inputs, their
settings validated, held by the swing stage by name, and configured from each energy's physics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc_modes.control.presets import preset, trot_anchored
from wbc_modes.control.settings import with_overrides
from wbc_modes.control.swing.reflexes import (
    DEFAULT_REFLEXES,
    Descent,
    DescentSettings,
    LateSearch,
    LateSearchSettings,
    ReflexContext,
    ReflexInputs,
    RoughLift,
    RoughLiftSettings,
    RoughnessMargin,
    RoughnessMarginSettings,
    ScuffReflex,
    ScuffSettings,
    SwingAdjustment,
    reflexes_with,
)
from wbc_modes.control.swing.settings import LENGTH_MARGIN
from wbc_modes.errors import ParameterError, WbcModesError

FRONT = [True, True, False, False]  # FL FR HL HR
CTX = ReflexContext(clearance=0.02, r_atk=0.19, omega_n=20.0, reach=0.24, reach_min=0.0, foot_radius=0.005)


def inputs(forces=None, t: float = 0.0, roughness: float = 0.0, flying: bool = False,
           scheduled: tuple[int, ...] = (1, 2), direction: int = 1) -> ReflexInputs:
    f = np.zeros((4, 2)) if forces is None else np.asarray(forces, dtype=np.float64)
    return ReflexInputs(t, f, 5.0, direction, roughness, flying, scheduled, FRONT)


def adjustment(attack=(0.3, 0.19, 0.3, 0.19)) -> SwingAdjustment:
    adj = SwingAdjustment()
    adj.clear(np.array(attack, dtype=np.float64))
    return adj


def test_the_class_defaults_are_the_physics_presets():
    """The presets hold every reflex with its class defaults (the design's rules), in the order they act; the
    measured presets (fixed lengths, no search) hold none."""
    assert preset("trot").swing_reflexes == DEFAULT_REFLEXES == preset("pronk").swing_reflexes
    assert [s.name for s in DEFAULT_REFLEXES] == ["roughness_margin", "rough_lift", "scuff", "late_search"]
    assert DEFAULT_REFLEXES == (RoughnessMarginSettings(), RoughLiftSettings(), ScuffSettings(), LateSearchSettings())
    assert RoughnessMarginSettings().factor == 3.0 and RoughLiftSettings().radii == 1.0
    assert ScuffSettings() == ScuffSettings(factor=1.0, hold=True, blocked_ratio=1.0)
    assert LateSearchSettings() == LateSearchSettings(length_margin=LENGTH_MARGIN, rate=None)
    assert trot_anchored().swing_reflexes == ()


def test_scuff_lifts_a_loaded_or_blocked_foot_by_factor_clearances():
    """Scuff: a normal force above δ_z, or blocked: pushed back (against the travel) by more than
    ``blocked_ratio`` × f_z + δ_z (a riser); a foot dragged over level ground (|f_x| ≤ μ f_z) is not blocked.
    A scuffing foot is lifted by ``factor`` × c, a blocked one is also held."""
    f = np.array([[0.0, 20.0],     # loaded from below: scuffs, not blocked
                  [-20.0, 20.0],   # dragged at μ = 1: scuffs, not blocked
                  [-30.0, 2.0],    # a riser ahead: blocked (and so scuffing) with almost no normal force
                  [30.0, 2.0]])    # pushed forward: neither
    rx = ScuffReflex()
    rx.configure(CTX)
    adj = adjustment()
    rx(inputs(f), adj)
    assert adj.lift == pytest.approx([0.02, 0.02, 0.02, 0.0]) and adj.hold.tolist() == [False, False, True, False]
    adj = adjustment()
    rx(inputs(-f * np.array([1.0, -1.0]), direction=-1), adj)  # walking towards -x: the mirror image
    assert adj.lift == pytest.approx([0.02, 0.02, 0.02, 0.0]) and adj.hold.tolist() == [False, False, True, False]
    sc, bl = ScuffReflex(ScuffSettings(blocked_ratio=0.5)).scuffs(f, 1, 5.0)
    assert bl.tolist() == [False, True, True, False] and sc.tolist() == [True, True, True, False]
    for settings in (ScuffSettings(hold=False), ScuffSettings(factor=2.0)):
        rx = ScuffReflex(settings)
        rx.configure(CTX)
        adj = adjustment()
        rx(inputs(f), adj)
        assert adj.lift == pytest.approx([0.02 * settings.factor] * 3 + [0.0])
        assert adj.hold.tolist() == [False, False, settings.hold, False]
    fixed = ScuffReflex()
    fixed.configure(CTX._replace(clearance=None))  # fixed tuck / sweep lengths: nothing to lift from
    adj = adjustment()
    fixed(inputs(f), adj)
    assert adj.lift.tolist() == [0.0] * 4 and adj.hold.tolist() == [False] * 4


def test_the_roughness_margin_and_the_rough_lift():
    """The margin is ``factor`` × the ground's roughness; the lift is freed once the margin the reflexes before
    it set exceeds ``radii`` foot radii (so it acts only after the margin); both only with ground following."""
    margin, lift = RoughnessMargin(), RoughLift()
    for r in (margin, lift):
        r.configure(CTX)
    adj = adjustment()
    margin(inputs(roughness=0.001), adj)
    lift(inputs(roughness=0.001), adj)
    assert adj.margin == pytest.approx(0.003) and adj.free_lift is False  # 3 mm < ρ = 5 mm
    adj = adjustment()
    margin(inputs(roughness=0.002), adj)
    lift(inputs(roughness=0.002), adj)
    assert adj.margin == pytest.approx(0.006) and adj.free_lift is True
    adj = adjustment()
    lift(inputs(roughness=0.01), adj)  # alone: no margin was set, nothing to free
    assert adj.free_lift is False
    half = RoughLift(RoughLiftSettings(radii=0.5))
    half.configure(CTX)
    adj = adjustment()
    adj.margin = 0.003
    half(inputs(), adj)
    assert adj.free_lift is True
    for r in (margin, lift):
        r.configure(CTX._replace(clearance=None))
    adj = adjustment()
    margin(inputs(roughness=0.01), adj)
    lift(inputs(roughness=0.01), adj)
    assert adj.margin == 0.0 and adj.free_lift is False


def test_a_late_end_reaches_for_the_ground_at_the_search_rate():
    """The late end's attack length grows at the rate up to the reach minus the margin, is held while its foot
    is loaded, grows on when it is late again, and a complete touch-down or a take-off ends the search."""
    rx = LateSearch(LateSearchSettings(length_margin=0.02, rate=0.5))
    rx.configure(CTX)
    assert rx.length == pytest.approx(0.22) and rx.rate == 0.5

    def tick(t: float, late_hind: bool = False, late_front: bool = False, attack=(0.3, 0.19, 0.3, 0.19),
             flying: bool = True) -> np.ndarray:
        # HL (2) and FR (1) scheduled: a loaded FR with HL unloaded makes the hind end late, and vice versa
        fz = [0.0, 30.0 if late_hind else 0.0, 30.0 if late_front else 0.0, 0.0]
        adj = adjustment(attack)
        rx(inputs(np.column_stack([np.zeros(4), fz]), t=t, flying=flying), adj)
        return adj.attack

    assert np.allclose(tick(1.0), [0.3, 0.19, 0.3, 0.19])  # nobody late
    assert tick(1.0, late_hind=True)[1] == pytest.approx(0.19)  # the hind end becomes late at t = 1 s
    assert tick(1.02, late_hind=True)[1] == pytest.approx(0.19 + 0.5 * 0.02)
    assert tick(1.02, late_hind=True, flying=False)[1] == pytest.approx(0.19)  # in stance it does nothing
    assert tick(1.2, late_hind=True)[1] == pytest.approx(0.22)  # capped at the longest length
    rx.event("touchdown", complete=False)  # single support: the late legs go on searching
    assert rx.searched[0] == pytest.approx(0.22)
    rx.event("touchdown", complete=True)
    assert rx.searched == (None, None)
    assert tick(2.0, late_hind=True)[1] == pytest.approx(0.19)
    assert tick(2.01, late_hind=True)[1] == pytest.approx(0.195)
    # its foot loaded on one tick (not late): the searched length is held, not dropped to the plan's
    assert tick(2.02)[1] == pytest.approx(0.195)
    assert tick(2.05)[1] == pytest.approx(0.195)
    # late again: it grows on from there, over the late ticks only
    assert tick(2.06, late_hind=True)[1] == pytest.approx(0.195 + 0.5 * 0.01)
    assert tick(2.07, attack=(0.3, 0.21, 0.3, 0.19))[1] == pytest.approx(0.21)  # never shorter than planned
    rx.event("takeoff", complete=True)
    assert rx.searched == (None, None)
    jump = LateSearch(LateSearchSettings(rate=math.inf))  # at once
    jump.configure(CTX)
    adj = adjustment()
    jump(inputs(np.array([[0, 0], [0, 0], [0, 30.0], [0, 0]]), flying=True), adj)
    assert adj.attack[3] == pytest.approx(0.24 - LENGTH_MARGIN)


def test_the_search_rate_follows_the_plan_and_the_pd():
    """Without a rate the search grows from r_atk to the longest length within one response time of the swing
    PD: (L − r_atk) ω_n; a longest length outside the reach is refused."""
    rx = LateSearch()
    rx.configure(CTX)
    L = 0.24 - LENGTH_MARGIN
    assert rx.rate == pytest.approx((L - 0.19) * 20.0)
    rx.configure(CTX._replace(r_atk=0.2, omega_n=30.0))
    assert rx.rate == pytest.approx((L - 0.2) * 30.0)
    with pytest.raises(ParameterError, match="longest length"):
        LateSearch(LateSearchSettings(length_margin=0.3)).configure(CTX)


@pytest.mark.parametrize("bad", [
    lambda: ScuffSettings(factor=-1.0), lambda: ScuffSettings(hold=1), lambda: ScuffSettings(blocked_ratio=math.nan),
    lambda: RoughnessMarginSettings(factor=-0.1), lambda: RoughLiftSettings(radii=math.inf),
    lambda: LateSearchSettings(length_margin=0.0), lambda: LateSearchSettings(rate=-1.0),
    lambda: LateSearchSettings(rate=True), lambda: DescentSettings(settling=0.0),
    lambda: DescentSettings(settling=-1.0), lambda: DescentSettings(settling=math.nan)])
def test_bad_reflex_settings_are_refused(bad):
    with pytest.raises(WbcModesError):
        bad()


def test_the_descent_lowers_the_clearance_over_what_the_flight_leaves_of_the_pds_settling():
    """c(t) = c min(1, |t_end − t| / T), T = min(max(n / (ζ ω_n) − t_fl, 0), t_st), t_end the plan's t_st until a
    stance has ended, then the last complete stance's measured duration: nothing before the descent, then linear to
    zero at the expected take-off and up again in a stance that outlasts it; no descent where the flight covers the
    PD's settling, nothing while the landing group flies or without ground-following lengths."""
    d = Descent(DescentSettings(settling=3.0))
    ctx = CTX._replace(decay=20.0)  # ζ ω_n = 20 / s: the PD settles (n = 3) in 0.15 s
    t_st = 0.1  # [s]

    def margin(age: float, t_fl: float = 0.1, flying: bool = False, c: ReflexContext = ctx) -> float:
        d.configure(c)
        adj = adjustment()
        adj.margin = 0.003  # e.g. a roughness margin before it: the descent subtracts from it
        d(ReflexInputs(0.0, np.zeros((4, 2)), 5.0, 1, 0.0, flying, (1, 2), FRONT, age, t_st, t_fl), adj)
        return adj.margin

    d.configure(ctx)
    assert math.isnan(d.expected_end)
    assert d.span(t_st, 0.1) == pytest.approx(0.05) and d.span(t_st, 0.0) == t_st and d.span(t_st, 0.2) == 0.0
    assert margin(0.0) == 0.003 and margin(0.05) == 0.003  # before the last 50 ms: c
    assert margin(0.075) == pytest.approx(0.003 - 0.02 * 0.5, abs=1e-15)  # half-way down
    assert margin(0.1) == pytest.approx(0.003 - 0.02, abs=1e-15)  # the planned take-off: clearance 0 (+ roughness)
    assert margin(0.125) == pytest.approx(0.003 - 0.02 * 0.5, abs=1e-15)  # outlasting it: up again at that rate
    assert margin(0.16) == 0.003  # ... and clear again after T
    assert margin(0.05, t_fl=0.0) == pytest.approx(0.003 - 0.02 * 0.5, abs=1e-15)  # no flight: the whole stance
    assert margin(0.099, t_fl=0.2) == 0.003  # the flight covers the PD's settling: no descent
    assert margin(0.13, t_fl=0.2) == 0.003  # ... also in a stance that outlasts its plan (T = 0: no division)
    assert margin(0.09, flying=True) == 0.003  # the landing group's own flight: the attack schedule, not this
    assert margin(0.09, c=ctx._replace(clearance=None)) == 0.003  # fixed lengths: nothing to lower
    assert margin(0.09, c=ctx._replace(decay=0.0)) == pytest.approx(0.003 - 0.02 * 0.9, abs=1e-15)  # undamped: all t_st
    # a stance that ended after 0.2 s (the last age seen when the take-off comes): the next one expects that end
    margin(0.2)
    d.event("takeoff", True)
    assert d.expected_end == 0.2
    assert margin(0.1) == 0.003  # the plan's take-off is no longer the one expected
    assert margin(0.175) == pytest.approx(0.003 - 0.02 * 0.5, abs=1e-15)
    assert margin(0.2) == pytest.approx(0.003 - 0.02, abs=1e-15)
    d.event("touchdown", False)  # a partial touch-down (single support) neither ends nor starts a stance
    assert d.expected_end == 0.2
    d.reset()
    assert math.isnan(d.expected_end) and margin(0.1) == pytest.approx(0.003 - 0.02, abs=1e-15)
    assert Descent().settings == DescentSettings(settling=3.0) and "descent" not in [r.name for r in DEFAULT_REFLEXES]


def test_the_descent_is_added_by_name_and_reaches_the_reflexes_inputs(monkeypatch):
    """Added by an override like any reflex; in a run the swing stage hands it the time since the stance group's
    touch-down (``inf`` in flight) and the plan's stance time."""
    from sim.scenarios import ScenarioConfig, make_scenario

    sc = make_scenario(ScenarioConfig("trot", energy=10.0, duration=0.35,
                                      options={"qp_save_dir": None, "controller": {"swing.descent": True}}))
    assert sc.ctrl.swing.reflex_names[-1] == "descent"
    seen = []
    orig = Descent.__call__

    def spy(self, inp, adj):
        seen.append((sc.ctrl.phase.in_stance, inp.stance_age, inp.stance_time))
        return orig(self, inp, adj)

    monkeypatch.setattr(Descent, "__call__", spy)
    while sc.step():
        pass
    t_st = float(sc.ctrl.plan.t_stance)
    assert len(seen) == 350 and all(ts == t_st for _, _, ts in seen)
    in_stance = [a for st, a, _ in seen if st]
    assert in_stance and all(0.0 <= a < 2 * t_st for a in in_stance)
    assert all(math.isinf(a) for st, a, _ in seen if not st) and any(not st for st, _, _ in seen)


def test_reflexes_are_added_removed_and_changed_by_name():
    """``reflexes_with`` and ``with_overrides(..., {"swing_reflexes": {...}})``: None removes a reflex, a dict
    changes some of its fields, True adds one with its defaults; unknown names and fields are named."""
    base = DEFAULT_REFLEXES
    out = reflexes_with(base, {"scuff": {"hold": False}, "roughness_margin": None})
    assert [s.name for s in out] == ["rough_lift", "scuff", "late_search"]
    assert out[1] == ScuffSettings(hold=False)
    assert [s.name for s in reflexes_with((), {"late_search": True})] == ["late_search"]
    assert reflexes_with(base, {"late_search": LateSearchSettings(rate=1.0)})[3].rate == 1.0
    with pytest.raises(ParameterError, match="unknown swing reflex 'skid'"):
        reflexes_with(base, {"skid": None})
    with pytest.raises(ParameterError, match="unknown ScuffSettings fields \\['lift'\\]"):
        reflexes_with(base, {"scuff": {"lift": 1.0}})
    with pytest.raises(ParameterError, match="expected None, a bool"):
        reflexes_with(base, {"scuff": 3})
    s = with_overrides(preset("trot"), {"swing_reflexes": {"late_search": None}})
    assert [r.name for r in s.swing_reflexes] == ["roughness_margin", "rough_lift", "scuff"]
    assert with_overrides(preset("trot"), {"swing_reflexes": ()}).swing_reflexes == ()
    with pytest.raises(ParameterError, match="names a reflex twice"):
        with_overrides(preset("trot"), {"swing_reflexes": (ScuffSettings(), ScuffSettings())})
    with pytest.raises(ParameterError, match="not a reflex's settings"):
        with_overrides(preset("trot"), {"swing_reflexes": ("scuff",)})
