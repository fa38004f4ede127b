"""The reduced model from a description (item 3) and the spring-design tool (item 4, paper §III).

Geometry: the elastic quadruped's Pinocchio model gives m = 4.29 kg (trunk 1.25 + 4 × (shoulder 0.636 + thigh
0.124) of Table II, shanks neglected as in §VI-A; Table I rounds to 4.3), I_b = 0.0993 kg m² (the same bodies
about their common CoM, which sits 6.9 mm below the hip line; Table I rounds to 0.1) and a = 0.165 m (the
shoulders' hip_x, exactly Table I's).  Locking every link instead adds the shanks: m = 4.53 kg.

Design: the paper's robot for 0.5–1.1 m/s at μ = 0.8, Table I's springs checked by the same checker as the
reference (the design takes ≈ 20 s).  The impossible requests run the full search to its end (15–35 s):
``slow``, but Solo8's two refusals (README, "Bring your own robot"); a one-point search checks the same error
path quickly.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from wbc_modes.design import DesignSettings, SpringDesigner, design_springs, evaluate_design
from wbc_modes.errors import DesignInfeasibleError, ParameterError, WbcModesError
from wbc_modes.gaits import GaitLibrary
from wbc_modes.modes import ManifoldSettings
from wbc_modes.params import GRAVITY, LegWorkspace, SagittalGeometry, SagittalParams
from wbc_modes.robot import description as robots
from wbc_modes.robot.model import RobotModel
from wbc_modes.robot.springs import JointSprings

SPEEDS = (0.5, 1.1)  # [m/s]
MU = 0.8
#: Small-budget settings for the error paths: one grid point, a lighter final manifold.
QUICK = DesignSettings(grid=1, max_evaluations=1, final_manifold=ManifoldSettings(n_orbits=20, n_interior=4))
NAMES = {"stability_support", "stability_swing", "gait_range", "speed_low", "speed_high", "speed_monotonic",
         "touchdown_load", "reach", "fold", "leg_angle", "knee_clearance", "spring_torque", "retract_torque",
         "swing_torque",
         "pitch_decoupling"}


@pytest.fixture(scope="module")
def eq() -> RobotModel:
    return RobotModel("elastic_quadruped")


@pytest.fixture(scope="module")
def designer(eq) -> SpringDesigner:
    """The paper robot's design problem (its evaluation cache is shared by the tests below)."""
    return SpringDesigner(eq, SPEEDS, MU)


@pytest.fixture(scope="module")
def table_i(designer):
    """Table I's springs (the description's) checked at full accuracy."""
    return designer.evaluate(10.0, 650.0, 0.21)


# ---------------------------------------------------------------------------------------------- item 3
def test_reduced_model_from_the_description_agrees_with_table_i(eq):
    paper = SagittalParams.paper()
    p = SagittalParams.from_robot(eq)
    assert p == eq.sagittal_params()  # one source of the numbers
    assert p.m == pytest.approx(1.25 + 4 * (0.636 + 0.124), rel=1e-12)
    assert p.m == pytest.approx(paper.m, abs=0.011)  # 4.29 vs 4.3: Table I rounds
    # I_b by hand: Table II's I_yy plus the parallel-axis terms at the hips (x = ±a) and thigh CoMs (z = -l/2)
    a, c_z = 0.165, 4 * 0.124 * -0.06 / 4.29
    i_b = 7e-3 + 4 * (1.5e-3 + 0.636 * a**2) + 4 * (5e-4 + 0.124 * (a**2 + 0.06**2)) - 4.29 * c_z**2
    assert p.I_b == pytest.approx(i_b, rel=1e-9)
    assert p.I_b == pytest.approx(paper.I_b, rel=0.01)  # 0.0993 vs 0.1: Table I rounds
    assert p.a == paper.a
    assert (p.k_alpha, p.k_r, p.r0, p.g) == (10.0, 650.0, 0.21, GRAVITY)
    pronk = SagittalParams.from_robot(eq, 11.0, 700.0, 0.2, pairs_in_stance=2)
    assert (pronk.k_alpha, pronk.k_r, pronk.r0) == (22.0, 1400.0, 0.2)
    geo = SagittalGeometry.from_robot(eq)
    assert geo.com_offset == pytest.approx((0.0, c_z), abs=1e-12)
    whole = SagittalGeometry.from_robot(eq, lump="whole")
    assert whole.m == pytest.approx(eq.total_mass) and whole.m == pytest.approx(4.53)  # + 4 shanks of 0.06 kg
    c_w = 4 * (0.124 * -0.06 + 0.06 * -0.18) / 4.53
    assert whole.com_offset == pytest.approx((0.0, c_w), abs=1e-12)
    i_w = i_b + 4.29 * c_z**2 + 4 * (1e-4 + 0.06 * (a**2 + 0.18**2)) - 4.53 * c_w**2
    assert whole.I_b == pytest.approx(i_w, rel=1e-9)
    with pytest.raises(ParameterError, match="lump"):
        SagittalGeometry.from_robot(eq, lump="legs")
    with pytest.raises(ParameterError, match="unstable in x"):
        SagittalParams.from_robot(eq, k_alpha=1.0)


def test_leg_workspace_from_lengths_and_joint_limits(eq):
    ws = LegWorkspace.from_robot(eq)
    assert ws.r_max == pytest.approx(0.24)  # knee straight
    assert ws.r_min == pytest.approx(0.24 * math.cos(1.4))  # knee folded to its 2.8 rad limit
    assert (ws.alpha_min, ws.alpha_max) == pytest.approx((-math.pi, math.pi))  # hips turn all round
    # hips within ±2 rad, knees within 2 rad of straight: for equal links β = q_hip + γ/2, γ the knee angle
    lim = {n: ((-2.0, 2.0), (0.0, 2.0) if eq.desc.legs[n].end == "front" else (-2.0, 0.0)) for n in eq.legs}
    box = LegWorkspace.from_legs(eq.legs.values(), lim)
    assert (box.r_min, box.r_max) == pytest.approx((0.24 * math.cos(1.0), 0.24), rel=1e-9)
    assert (box.alpha_min, box.alpha_max) == pytest.approx((-1.0, 1.0), abs=1e-9)
    assert box.contains(0.5, 0.2) and not box.contains(1.1, 0.2) and not box.contains(0.0, 0.1)
    # every point of the box is reached within the limits by each leg's IK
    a, r = np.meshgrid(np.linspace(-0.999, 0.999, 9), np.linspace(box.r_min + 1e-6, box.r_max - 1e-6, 7))
    for name, leg in eq.legs.items():
        foot = np.stack([leg.hip[0] + r * np.sin(a), leg.hip[1] - r * np.cos(a)], axis=-1)
        q = leg.ik(foot)
        (h_lo, h_hi), (k_lo, k_hi) = lim[name]
        assert np.all((q[..., 0] >= h_lo - 1e-9) & (q[..., 0] <= h_hi + 1e-9)), name
        assert np.all((q[..., 1] >= k_lo - 1e-9) & (q[..., 1] <= k_hi + 1e-9)), name
    with pytest.raises(ParameterError, match="alpha_min < alpha_max"):
        LegWorkspace.from_legs(eq.legs.values(), {n: ((-0.9, 0.9), v[1]) for n, v in lim.items()})
    with pytest.raises(ParameterError, match="r_min < r_max"):
        LegWorkspace(0.3, 0.2, -1.0, 1.0)


# ---------------------------------------------------------------------------------------------- the checker
def test_table_i_by_the_checker_matches_the_planner_and_the_springs(eq, table_i):
    ev = table_i
    assert ev.accuracy == "full" and {c.name for c in ev.constraints} == NAMES
    assert ev.feasible and all(c.satisfied for c in ev.constraints)
    m = {c.name: c for c in ev.constraints}
    w = 4.29 * GRAVITY
    z_eq = 0.21 - w / (2 * 650.0)
    assert m["stability_support"].value == pytest.approx(2 * 650 * 0.21 / w)
    assert m["stability_swing"].value == pytest.approx(10.0 / (w * z_eq / 2))
    assert m["pitch_decoupling"].value < 1e-12  # §III-B: the swing orbits do not pitch
    assert {c.units for c in ev.constraints} >= {"N", "m", "rad", "N m", "m/s"}
    assert ev.score == pytest.approx(min(c.normalized for c in ev.constraints)) and ev.binding.normalized == ev.score
    # the operating energies are where the project's own planner (same model, mu) runs at v_min and v_max
    lib = GaitLibrary(SagittalParams.from_robot(eq), mu=MU)
    planner = lib.planner("trot")
    e_a, e_b = ev.operating_energies
    assert planner.speed(e_a) == pytest.approx(SPEEDS[0], abs=1e-4)
    assert planner.speed(e_b) == pytest.approx(SPEEDS[1], abs=1e-4)
    assert ev.speed_map.speed_at(12.0) == pytest.approx(planner.speed(12.0), abs=0.01)
    assert m["speed_low"].value == pytest.approx(planner.speed(planner.gait_energy_range[0] + 1e-4), abs=0.01)
    # spring torque: the pair springs' torque at the attack configurations (the fastest gait's is the largest)
    plan = planner.touchdown(e_b)
    springs = JointSprings(eq.desc)
    tau = np.abs(springs.pairs[0].torques_exact(springs.pairs[0].configuration(plan.p_atk)))
    assert m["spring_torque"].value == pytest.approx(tau.max(), rel=1e-6)
    # swing torque: the swing the controller flies (its own flight controller replayed on the plan, the settings
    # of its physics design), the pair shortened: the fastest gait's is the largest
    from wbc_modes.control.swing.design import SwingDesign, SwingGeometry, swing_settings_from_plan
    from wbc_modes.control.swing.replay import flown_swing

    sw_plan = planner.touchdown(e_b)
    sw_set = swing_settings_from_plan(sw_plan, planner.model, SwingGeometry.of(eq), "trot", SwingDesign(clearance=0.02))
    fs = flown_swing(eq, springs, planner.model, sw_plan, sw_set, "trot")
    tau_sw = np.abs(fs.tau_spring)[fs.shortened(float(sw_plan.r_atk))]
    assert m["swing_torque"].value == pytest.approx(tau_sw.max(), rel=1e-6) and m["swing_torque"].limit == 8.0
    sweep = np.array([mode == "sweep" for mode in fs.mode])  # under the other pair's stance: the feet clear by c
    assert sweep.any() and fs.clearance[sweep].min() > 0.5 * 0.02
    # knee clearance: at most the knee joints' height (Pinocchio) of the stance pair at the attack configuration
    import pinocchio as pin

    rho = eq.desc.foot_radius
    x_b = np.array([0.0, plan.x_b[1] + rho, 0.0])  # the full robot stands ρ higher than the reduced model
    a_h, r_h, a_f, r_f = plan.p_atk
    pair = eq.desc.diagonal_pairs[0]
    feet = {pair[0]: -eq.hip_offset + r_h * np.sin(a_h), pair[1]: eq.hip_offset + r_f * np.sin(a_f)}
    q = eq.stance_configuration(x_b, feet_x=feet, legs=pair)
    pin.forwardKinematics(eq.model, eq.data, q)
    knees = [float(eq.data.oMi[eq.model.getJointId(eq.desc.legs[n].knee)].translation[2]) for n in pair]
    assert np.allclose(eq.foot_positions(q, pair)[:, 1], rho)  # the feet stand on the ground
    assert 0.0 < m["knee_clearance"].value <= min(knees) + 1e-9 and m["knee_clearance"].value > 0.5 * min(knees)
    assert m["reach"].value == pytest.approx(plan.r_atk, abs=2e-3)  # the longest leg is the attack one
    assert m["touchdown_load"].value == pytest.approx(min(planner.touchdown(e_a).grf_touchdown[1::2]), rel=1e-6)
    q_fix = np.abs(springs.torques(eq.desc.q_fix_joints())).max()
    assert m["retract_torque"].value == pytest.approx(q_fix)
    json.dumps(ev.as_dict())


def test_unstable_springs_are_reported_by_the_stability_condition(eq):
    d = SpringDesigner(eq, SPEEDS, MU)
    ev = d.evaluate(3.0, 650.0, 0.21, accuracy="search")
    assert [c.name for c in ev.constraints] == ["stability_support", "stability_swing"]
    assert not ev.feasible and ev.binding.name == "stability_swing" and ev.binding.value < 1.0
    assert ev.speed_map is None and ev.operating_energies is None
    assert d.evaluate(3.0, 650.0, 0.21, accuracy="search") is ev  # cached
    assert evaluate_design(eq, 3.0, 650.0, 0.21, SPEEDS, MU, accuracy="search").constraints == ev.constraints
    with pytest.raises(ParameterError, match="accuracy"):
        d.evaluate(10.0, 650.0, 0.21, accuracy="coarse")


@pytest.mark.parametrize("speeds", [(1.1, 0.5), (0.0, 1.0), (0.5, math.inf), "fast"])
def test_bad_requests(eq, speeds):
    with pytest.raises(ParameterError):
        SpringDesigner(eq, speeds, MU)


def test_search_parametrisation_sets_the_stability_ratios(eq):
    d = SpringDesigner(eq, SPEEDS, MU)
    k_alpha, k_r, r0 = d.from_search(np.array([math.log(2.0), math.log(0.1), 0.8]))
    sup, swing = d.geometry.stability_ratios(k_alpha, k_r, r0)
    assert swing == pytest.approx(2.0) and sup == pytest.approx(0.8 / 0.1) and r0 == pytest.approx(0.8 * 0.24)


def test_too_weak_motors_raise_with_the_torque_named(eq):
    """With 0.5 N m motors no design holds its legs (small budget: one grid point, no reference)."""
    weak = dataclasses.replace(eq.desc, torque_limits={j: 0.5 for j in eq.desc.torque_limits})
    d = SpringDesigner(weak, SPEEDS, MU, QUICK)
    with pytest.raises(DesignInfeasibleError) as e:
        d.design(reference=False)
    assert e.value.constraint in ("spring_torque", "retract_torque") and e.value.margin < -1.0
    assert e.value.units == "N m" and e.value.constraint in str(e.value) and "short by" in str(e.value)
    assert isinstance(e.value, WbcModesError) and e.value.evaluation.accuracy == "full"


# ---------------------------------------------------------------------------------------------- the search
@pytest.fixture(scope="module")
def paper_design(designer):
    """The design for 0.5-1.1 m/s at mu = 0.8 (once per module: the search computes its manifolds and plans)."""
    return designer.design()


def test_design_for_the_paper_robot_is_at_least_as_good_as_table_i(paper_design, table_i, tmp_path):
    res = paper_design
    assert res.reference is not None
    assert (res.reference.k_alpha, res.reference.k_r, res.reference.r0) == (10.0, 650.0, 0.21)
    assert res.reference is table_i  # the same checker, the same evaluation
    assert res.evaluation.accuracy == "full" and {c.name for c in res.evaluation.constraints} == NAMES
    assert all(c.satisfied for c in res.evaluation.constraints)
    assert res.score >= res.reference.score
    e_a, e_b = res.evaluation.operating_energies
    assert res.evaluation.speed_map.speed_at(e_a) == pytest.approx(SPEEDS[0], abs=0.02)
    assert res.evaluation.speed_map.speed_at(e_b) == pytest.approx(SPEEDS[1], abs=0.02)
    assert res.geometry.params(res.k_alpha, res.k_r, res.r0).z_eq > 0.0  # a valid reduced model
    json.dumps(res.as_dict())
    from sim.figures.design import plot_design

    png = plot_design(res, tmp_path / "design.png")
    assert png.stat().st_size > 10_000


def test_cli_design_writes_json_and_figure(paper_design, monkeypatch, tmp_path, capsys):
    from sim.cli import main
    from wbc_modes import design

    seen = {}

    def fake(robot, speeds, mu, settings):
        seen.update(robot=robot, speeds=speeds, mu=mu, settings=settings)
        return paper_design

    monkeypatch.setattr(design, "design_springs", fake)
    rc = main(["design", "--robot", "elastic_quadruped", "--speeds", "0.5", "1.1", "--json",
               str(tmp_path / "d.json"), "--plot", str(tmp_path / "d.png"), "--max-evaluations", "30"])
    assert rc == 0 and seen == {"robot": "elastic_quadruped", "speeds": (0.5, 1.1), "mu": 0.8,
                                "settings": DesignSettings(max_evaluations=30)}  # the other budgets: defaults
    out = capsys.readouterr().out
    assert "design: k_alpha" in out and "reference" in out and "spring_torque" in out
    data = json.loads((tmp_path / "d.json").read_text())
    assert data["k_alpha"] == pytest.approx(paper_design.k_alpha) and data["reference"]["k_r"] == 650.0
    assert (tmp_path / "d.png").stat().st_size > 10_000


@pytest.mark.slow
def test_impossible_speed_range_raises_with_the_binding_constraint(eq):
    with pytest.raises(DesignInfeasibleError) as e:
        design_springs(eq, (0.5, 5.0), MU, reference=False)
    assert e.value.margin < 0.0 and e.value.constraint in str(e.value)
    assert e.value.constraint == e.value.evaluation.binding.name and not e.value.evaluation.feasible


@pytest.mark.slow
def test_too_weak_motors_raise_after_the_full_search(eq):
    weak = dataclasses.replace(eq.desc, torque_limits={j: 0.5 for j in eq.desc.torque_limits})
    with pytest.raises(DesignInfeasibleError) as e:
        design_springs(weak, SPEEDS, MU, reference=False)
    assert e.value.constraint in ("spring_torque", "retract_torque") and e.value.margin < 0.0


def test_design_runs_on_a_user_variant(tmp_path):
    """The tool on a generated variant (item 6): a heavier trunk and longer shanks, a one-point search."""
    (tmp_path / "v.toml").write_text("[trunk]\nmass = 1.5\n[shank]\nlength = 0.14\n")
    folder = robots.generate_elastic_quadruped(tmp_path / "v.toml", tmp_path / "variant")
    d = SpringDesigner(str(folder), (0.5, 1.0), MU, QUICK)
    assert d.geometry.m == pytest.approx(1.5 + 4 * (0.636 + 0.124)) and d.geometry.workspace.r_max == pytest.approx(0.26)
    res = d.design(reference=False)  # the centre of the search box already works for this robot
    assert res.n_evaluations == 1 and res.reference is None and res.geometry == d.geometry
    assert res.evaluation.feasible and {c.name for c in res.evaluation.constraints} == NAMES
    assert res.r0 == pytest.approx(0.775 * 0.26)  # the box centre in r0 / r_max


@pytest.mark.slow  # ≥ 10 s on 2 cores: `make test-all`
def test_solo8_has_no_design_its_motors_can_hold():
    """Solo8's 2.7 N m motors cannot hold legs against springs that carry its trunk (README, "Bring your own
    robot"): the search ends on a torque constraint, the swing pair's along the swing the controller flies."""
    with pytest.raises(DesignInfeasibleError) as e:
        design_springs("solo8", (0.36, 0.6), MU, reference=False)
    assert e.value.constraint in ("swing_torque", "spring_torque", "retract_torque") and e.value.units == "N m"


@pytest.mark.slow  # ≥ 10 s on 2 cores: `make test-all`
def test_solo8_holds_its_flown_swing_only_with_the_whole_torque_and_half_the_clearance():
    """The Solo8 block is its motors' margin along the swing it flies: at 0.8 τ_max the search for 0.45-0.65 m/s
    ends on the swing pair's torque even with a 1 cm clearance; with the swing pair allowed the whole τ_max and a
    1 cm clearance a design exists, and the flown swing's torque is what binds it."""
    speeds = (0.45, 0.65)
    with pytest.raises(DesignInfeasibleError) as e:
        design_springs("solo8", speeds, MU, settings=DesignSettings(swing_clearance=0.01), reference=False)
    assert e.value.constraint == "swing_torque" and e.value.units == "N m" and e.value.margin < 0
    res = design_springs("solo8", speeds, MU, settings=DesignSettings(swing_clearance=0.01, swing_torque_fraction=1.0),
                         reference=False)
    sw = next(c for c in res.evaluation.constraints if c.name == "swing_torque")
    assert res.evaluation.feasible and sw.limit == pytest.approx(2.7)  # [N m] the whole of Solo8's motors
    assert sw.value > 0.8 * 2.7 and res.evaluation.binding.name == "swing_torque"


def test_a1s_committed_springs_are_its_design_with_every_margin_met():
    """Issue 31's fallback robot: the planar A1 (robots/a1_planar, hip abduction locked), its swing legs held at
    the least-torque angle, has a design for 0.3-0.65 m/s with every margin >= 0 at 0.8 τ_max, checked at full
    accuracy; the description's springs are that design's (spring_design.json, written by ``wbc-modes design``)."""

    folder = robots.HERE / "a1_planar"
    desc, design = robots.load("a1_planar"), json.loads((folder / "spring_design.json").read_text())
    assert desc.gait["swing_hold"] == "least_torque"
    assert (design["request"]["v_min"], design["request"]["v_max"]) == (0.3, 0.65)
    for k in ("k_alpha", "k_r", "r0"):
        assert desc.springs[k] == pytest.approx(design[k], rel=1e-5)
    ev = design["evaluation"]
    assert ev["feasible"] and ev["accuracy"] == "full"
    margins = {c["name"]: c for c in ev["constraints"]}
    assert all(c["normalized"] >= 0.0 for c in margins.values()), {n: c["normalized"] for n, c in margins.items()}
    sw = margins["swing_torque"]
    assert sw["limit"] == pytest.approx(0.8 * 33.5) and sw["value"] <= sw["limit"]


@pytest.mark.slow  # a design search (≈ 16 s, more on a cold cache)
def test_a1s_design_search_finds_its_committed_springs(tmp_path):
    """The command recorded in spring_design.json's request (the search budget included) makes it again."""
    from sim.cli import main

    req = json.loads((robots.HERE / "a1_planar" / "spring_design.json").read_text())["request"]
    assert main(["design", "--robot", "a1_planar", "--speeds", str(req["v_min"]), str(req["v_max"]), "--grid",
                 str(req["grid"]), "--max-evaluations", str(req["max_evaluations"]), "--n-final", str(req["n_final"]),
                 "--json", str(tmp_path / "d.json")]) == 0
    res = json.loads((tmp_path / "d.json").read_text())
    assert res["evaluation"]["feasible"] and res["request"] == req
    d = robots.load("a1_planar").springs
    assert (res["k_alpha"], res["k_r"], res["r0"]) == pytest.approx((d["k_alpha"], d["k_r"], d["r0"]), rel=1e-4)


def test_the_design_command_takes_the_search_budget(capsys):
    from sim.cli import main

    for flag in ("--grid", "--max-evaluations", "--n-final"):
        assert main(["design", "--robot", "a1_planar", "--speeds", "0.3", "0.65", flag, "0"]) != 0
        assert f"argument {flag}: must be an integer >= 1, got '0'" in capsys.readouterr().err
