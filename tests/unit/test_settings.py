"""Controller settings, presets and the gait library: validated on construction, no setattr at run time."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from wbc_modes.control import presets
from wbc_modes.control.qp import QPSettings
from wbc_modes.control.settings import (
    ContactSettings,
    ControllerSettings,
    EnergySchedule,
    ModeGains,
    SwingSettings,
    with_overrides,
)
from wbc_modes.errors import EnergyOutOfRangeError, ParameterError, PlanningError
from wbc_modes.gaits import GaitLibrary, paper_library


@pytest.mark.parametrize("cls, field, bad", [
    (ContactSettings, "force_threshold", 0.0), (ContactSettings, "takeoff_dwell", -1e-3),
    (ContactSettings, "stretch_margin", math.nan), (ContactSettings, "contact_rule", "per_leg"),
    (ContactSettings, "force_source", "magic"),
    (ContactSettings, "touchdown_window", -0.01), (ContactSettings, "touchdown_window", math.nan),
    (ContactSettings, "takeoff_apex_margin", math.inf), (ContactSettings, "takeoff_apex_margin", "0.01"),
    (ContactSettings, "takeoff_apex_margin", True),
    (SwingSettings, "kp", -1.0), (SwingSettings, "tuck_length", 0.0), (SwingSettings, "target_rate", 0.0),
    (SwingSettings, "extend_angle_tol", -0.1), (SwingSettings, "fit_attack_length", math.inf),
    (EnergySchedule, "ramp_per_stride", 0.0), (ModeGains, "gamma", -1.0), (ModeGains, "K", (1.0, -1.0, 1.0)),
    (ControllerSettings, "gait", "gallop"), (ControllerSettings, "tau_limits", (1.0,) * 7),
    (ControllerSettings, "joint_friction", -0.1), (ControllerSettings, "delay_contrast", 1.0),
    (ControllerSettings, "delay_min_samples", 0), (ControllerSettings, "delay_max_ticks", 2.5), (ControllerSettings, "qp", {"mu": 0.8}),
])
def test_bad_values_are_refused_by_name(cls, field, bad):
    with pytest.raises(ParameterError, match=field):
        cls(**{field: bad})


def test_settings_are_frozen():
    s = presets.trot()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.contact.force_threshold = 1.0  # type: ignore[misc]


def test_mode_gains_accept_scalar_diagonal_or_matrix():
    assert ModeGains(K=10.0).K == ModeGains(K=(10.0, 10.0, 10.0)).K == ModeGains(K=np.eye(3) * 10).K
    assert np.allclose(ModeGains().as_kwargs()["D"], np.diag([13.0, 13.0, 30.0]))


def test_energy_schedule_ramps_per_stride_both_ways():
    e = EnergySchedule(1.0)
    assert e.path(10.0, 12.5) == [11.0, 12.0, 12.5]
    assert e.path(14.0, 12.0) == [13.0, 12.0]
    assert e.next_energy(10.0, 10.0) == 10.0


def test_presets_keep_the_measured_numbers():
    t, p = presets.trot(), presets.pronk()
    assert (t.contact.contact_rule, t.contact.stretch_margin, t.contact.takeoff_feasibility) == ("per_foot", 0.0, False)
    assert (p.contact.contact_rule, p.contact.stretch_margin, p.contact.takeoff_feasibility) == ("per_end", None, True)
    # the trot's flight rule and both gaits' single support (docs/robustness_notes.md)
    assert t.contact.takeoff_apex_margin == 0.0 and t.contact.single_support_after == t.contact.takeoff_block == 0.03
    assert p.contact.takeoff_apex_margin is None and p.contact.single_support_after == p.contact.takeoff_block
    assert presets.trot_anchored().contact.single_support_after is None  # the paper's rule
    assert t.qp.mu == p.qp.mu == 0.8
    assert t.qp.fz_min == t.contact.force_threshold == 5.0 and p.qp.fz_min == p.contact.force_threshold  # δ_z
    lo, hi = presets.trot_swing(10.0), presets.trot_swing(14.0)
    assert (lo.tuck_length, lo.sweep_length, lo.target_rate) == (0.15, 0.15, math.inf)
    assert (hi.tuck_length, hi.sweep_length, hi.target_rate, hi.retraction_rate) == pytest.approx((0.11, 0.12, 10, 5))
    assert presets.trot_swing(20.0) == hi  # clamped outside 10–14 J
    assert presets.pronk_swing(10.0).kp == 30.0 and presets.pronk_swing(14.0).kp == 10.0
    with pytest.raises(ParameterError, match="no preset for gait 'bound'"):
        presets.preset("bound")


def test_overrides_by_field_or_group_and_over_the_schedule():
    s = with_overrides(presets.trot_anchored(), {"fz_min": 6.0, "force_threshold": 7.0, "kp": 6.0, "K": 12.0,
                                        "qp_save_dir": None, "energy": {"ramp_per_stride": 0.5}})
    assert s.qp.fz_min == 6.0 and s.contact.force_threshold == 7.0 and s.energy.ramp_per_stride == 0.5
    assert s.mode.K == ModeGains(K=12.0).K
    assert s.swing_for(10.0).kp == 6.0 and s.swing_for(14.0).kp == 6.0  # held over the schedule
    assert s.swing_for(14.0).tuck_length == presets.trot_swing(14.0).tuck_length  # the rest still scheduled
    off = with_overrides(presets.trot(), {"swing_schedule": None, "tuck_length": 0.13})
    phys = with_overrides(presets.trot(), {"kp": 6.0})  # the default (physics) schedule, kp held
    assert phys.swing_for(14.0).kp == 6.0
    assert phys.swing_for(14.0).sweep_length == presets.trot().swing_for(14.0).sweep_length
    assert off.swing_schedule is None and off.swing_for(14.0).tuck_length == 0.13
    with pytest.raises(ParameterError, match="unknown controller setting 'gain'"):
        with_overrides(presets.trot(), {"gain": 1.0})
    with pytest.raises(ParameterError, match="kp"):
        with_overrides(presets.trot(), {"kp": -1.0})
    with pytest.raises(ParameterError, match="contact"):
        with_overrides(presets.trot(), {"contact": 3.0})


def test_swing_schedule_must_return_swing_settings():
    s = ControllerSettings(swing_schedule=lambda e: {"kp": 1.0})  # type: ignore[arg-type, return-value]
    with pytest.raises(ParameterError, match="must return SwingSettings"):
        s.swing_for(10.0)


def test_gait_library_owns_one_model_per_gait_and_one_mu(model):
    lib = GaitLibrary(model.params, mu=0.8)
    trot, pronk = lib["trot"], lib["pronk"]
    assert lib["trot"] is trot  # built once
    assert trot.planner.mu == pronk.planner.mu == 0.8
    assert pronk.model.params.k_alpha == 2 * trot.model.params.k_alpha  # both pairs in parallel (§VI-A)
    assert pronk.model.params.k_r == 2 * trot.model.params.k_r and pronk.model.params.m == trot.model.params.m
    with pytest.raises(ParameterError, match="unknown gait 'canter'"):
        lib["canter"]
    with pytest.raises(ParameterError):
        GaitLibrary(model.params, mu=-1.0)
    with pytest.raises(ParameterError):
        GaitLibrary(model.params, energy_range=(20.0, 10.0))


def test_speed_to_energy_map_is_the_planners_inverse():
    lib = paper_library(0.8)
    e = lib.energy_for_speed("trot", 0.7)
    assert lib.planner("trot").speed(e) == pytest.approx(0.7, abs=1e-6)
    assert e == pytest.approx(9.94, abs=0.005)  # μ = 0.8 (with μ = 1.0 it would be 10.08 J)
    assert paper_library(1.0).energy_for_speed("trot", 0.7) == pytest.approx(10.08, abs=0.005)
    with pytest.raises((PlanningError, EnergyOutOfRangeError)):
        lib.energy_for_speed("trot", 5.0)
    with pytest.raises(ParameterError):
        lib.energy_for_speed("trot", -1.0)


def test_qp_settings_reach_the_stack():
    from wbc_modes.control.qp import default_stack

    stack = default_stack(np.diag([4.3, 4.3, 0.1]), QPSettings(mu=0.6, fz_min=3.0))
    assert stack["friction_cone"].mu == 0.6 and stack["normal_force"].fz_min == 3.0


def test_pitch_damping_follows_the_planned_stance(model):
    """ModeGains.pitch_rate_decay: D_φφ = ln(1/ρ) / t_stance(E^d) on the controller, at start and after each E^d
    change; the default pronk uses ρ = 0.01 (the paper's 30 s⁻¹ on its 14 J trot), the trot and the anchored presets
    a fixed D."""
    import math

    from wbc_modes.control.controller import WholeBodyController
    from wbc_modes.control.presets import PITCH_RATE_DECAY, preset
    from wbc_modes.control.settings import ModeGains
    from wbc_modes.errors import ParameterError
    from wbc_modes.gaits import GaitLibrary
    from wbc_modes.robot import description as robots
    from wbc_modes.robot.model import RobotModel
    from wbc_modes.robot.springs import JointSprings

    desc = robots.load("elastic_quadruped")
    robot, springs, lib = RobotModel(desc), JointSprings(desc), GaitLibrary(model.params, mu=0.8)
    assert preset("pronk").mode.pitch_rate_decay == PITCH_RATE_DECAY == 0.01
    assert preset("trot").mode.pitch_rate_decay is None and preset("pronk", "anchored").mode.pitch_rate_decay is None
    for gait in ("trot", "pronk"):
        s = with_overrides(preset(gait), {"pitch_rate_decay": PITCH_RATE_DECAY})
        c = WholeBodyController(robot, springs, s, lib, energy=14.0)
        for e in (14.0, 15.0):
            c.begin(e)
            t_s = lib[gait].planner.touchdown(e).t_stance
            assert c.mode.D[2, 2] == pytest.approx(math.log(100.0) / t_s, rel=1e-12)
            assert c.mode.D[0, 0] == 13.0 and c.mode.D[1, 1] == 13.0
    trot14 = math.log(100.0) / lib["trot"].planner.touchdown(14.0).t_stance
    assert trot14 == pytest.approx(30.0, rel=0.05)  # the paper's value where it was tuned
    for s in (preset("trot"), preset("pronk", "anchored")):
        fixed = WholeBodyController(robot, springs, s, lib, energy=14.0)
        fixed._apply_energy(15.0)
        assert fixed.mode.D[2, 2] == 30.0
    for bad in (0.0, 1.0, -0.1, float("nan"), True):
        with pytest.raises(ParameterError, match="pitch_rate_decay"):
            ModeGains(pitch_rate_decay=bad)


@pytest.mark.parametrize("zeta", [0.5, 1.0, 2.0])
def test_pitch_stiffness_gives_the_damping_ratio(zeta):
    """ModeGains.pitch_damping_ratio: K_φφ = (D_φφ / 2ζ)², so the pitch error of eq. (17), ë = −K e − D ė, has the
    damping ratio ζ (checked on the eigenvalues of its state matrix); the other gains stay as given."""
    g = ModeGains(pitch_damping_ratio=zeta)
    K, D = g.stiffness(), np.array(g.D)
    assert K[0, 0] == 10.0 and K[1, 1] == 10.0 and not np.any(K - np.diag(np.diag(K)))
    lam = np.linalg.eigvals(np.array([[0.0, 1.0], [-K[2, 2], -D[2, 2]]]))
    omega = math.sqrt(abs(lam[0] * lam[1]))  # |λ1 λ2| = ω², -(λ1 + λ2) = 2 ζ ω
    assert float(-(lam[0] + lam[1]).real) / (2.0 * omega) == pytest.approx(zeta, rel=1e-9)
    assert np.array_equal(g.as_kwargs()["K"], K)
    D2 = g.damping(0.1) * 2.0  # K follows the damping it is given
    assert g.stiffness(D2)[2, 2] == pytest.approx((D2[2, 2] / (2.0 * zeta)) ** 2, rel=1e-12)
    assert ModeGains(pitch_damping_ratio=None).stiffness()[2, 2] == 10.0  # None: K as given
    assert ModeGains().pitch_damping_ratio == 1.0  # the default trot's: critically damped


def test_pitch_stiffness_on_the_controller(model):
    """The default trot's pitch is critically damped (ζ = 1: K_φφ = (30 / 2)² = 225 s⁻²); the pronk with the per-energy
    damping of its plan has K_φφ following D_φφ at every E^d; the pronk and anchored presets keep K = 10."""
    from wbc_modes.control.controller import WholeBodyController
    from wbc_modes.control.presets import preset
    from wbc_modes.robot import description as robots
    from wbc_modes.robot.model import RobotModel
    from wbc_modes.robot.springs import JointSprings

    desc = robots.load("elastic_quadruped")
    robot, springs, lib = RobotModel(desc), JointSprings(desc), GaitLibrary(model.params, mu=0.8)
    assert preset("trot").mode.pitch_damping_ratio == 1.0
    assert preset("pronk").mode.pitch_damping_ratio is None and preset("trot", "anchored").mode.pitch_damping_ratio is None
    trot = WholeBodyController(robot, springs, preset("trot"), lib, energy=14.0)
    assert trot.mode.K[2, 2] == 225.0 and trot.mode.K[0, 0] == 10.0
    pronk = WholeBodyController(robot, springs, with_overrides(preset("pronk"), {"pitch_damping_ratio": 1.0}), lib,
                                energy=14.0)
    for e in (14.0, 15.0):
        pronk._apply_energy(e)
        assert pronk.mode.K[2, 2] == pytest.approx(pronk.mode.D[2, 2] ** 2 / 4.0, rel=1e-12)
    assert pronk.mode._MK_f[8] == pytest.approx(float(model.M_b[2, 2]) * pronk.mode.K[2, 2], rel=1e-12)
    for s in (preset("pronk"), preset("trot", "anchored")):
        assert WholeBodyController(robot, springs, s, lib, energy=14.0).mode.K[2, 2] == 10.0
    for bad in (0.0, -1.0, float("nan"), float("inf"), True, "1"):
        with pytest.raises(ParameterError, match="pitch_damping_ratio"):
            ModeGains(pitch_damping_ratio=bad)


def test_the_active_pitch_pronk_and_the_controllers_check_of_passive_axes(model):
    """The pronk's ``active_pitch`` variant leaves only the pitch out of the passive motion, critically damped; the
    controller refuses ``passive_axes`` without x or z (the swing modes move along both) for either gait."""
    from wbc_modes.control.controller import WholeBodyController
    from wbc_modes.control.presets import preset
    from wbc_modes.robot import description as robots
    from wbc_modes.robot.model import RobotModel
    from wbc_modes.robot.springs import JointSprings

    desc = robots.load("elastic_quadruped")
    robot, springs, lib = RobotModel(desc), JointSprings(desc), GaitLibrary(model.params, mu=0.8)
    s = preset("pronk", "active_pitch")
    assert s.qp.passive_axes == (True, True, False) and s.mode.pitch_damping_ratio == 1.0
    assert preset("pronk").qp.passive_axes == preset("trot").qp.passive_axes == (True, True, True)
    base = dataclasses.replace(s, qp=dataclasses.replace(s.qp, passive_axes=(True, True, True)),
                               mode=dataclasses.replace(s.mode, pitch_damping_ratio=None))
    d = preset("pronk")  # nothing else differs from the default pronk (its swing schedule: an equal new object)
    assert repr(base.swing_schedule) == repr(d.swing_schedule)
    assert dataclasses.replace(base, swing_schedule=d.swing_schedule) == d
    ctrl = WholeBodyController(robot, springs, s, lib, energy=14.0)
    assert ctrl.qp["trunk_wrench"].passive_axes == (True, True, False)
    assert ctrl.mode.K[2, 2] == pytest.approx(ctrl.mode.D[2, 2] ** 2 / 4.0, rel=1e-12)
    for gait in ("trot", "pronk"):
        for axes, name in (((False, True, True), "x"), ((True, False, False), "z")):
            bad = dataclasses.replace(preset(gait), qp=dataclasses.replace(preset(gait).qp, passive_axes=axes))
            msg = rf"passive_axes leaves out {name}, but the swing eigenmanifold moves along it"
            with pytest.raises(ParameterError, match=msg):
                WholeBodyController(robot, springs, bad, lib, energy=14.0)
