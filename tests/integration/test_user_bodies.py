"""Bodies a user adds with PyBullet's own API are ground like the world's own: the feet sense them, a trunk or
knee touching one is a fall, and the trot crosses a box step as it crosses the terrain option's step."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from sim.scenarios import ScenarioConfig, make_scenario
from sim.world import _shape_friction_sign

STEP_X, STEP_H = 3.0, 0.01  # [m]


def _run(box: bool) -> tuple[dict, list[float]]:
    opts = {} if box else {"disturbances": {"ground": {"terrain": "step", "step_height": STEP_H, "x_start": STEP_X}}}
    sc = make_scenario(ScenarioConfig("trot", energy=14.0, duration=5.0, options=opts))
    if box:  # a 1 cm step from x = 3 m on, added with PyBullet's API
        cid = sc.world.client
        half = [4.0, 0.5, STEP_H / 2]
        body = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=cid),
                                  basePosition=[STEP_X + half[0], 0.0, STEP_H / 2], physicsClientId=cid)
        pb.changeDynamics(body, -1, lateralFriction=1.0, physicsClientId=cid)
    on_step = []  # the normal force of feet standing on the step
    while sc.step():
        st = sc.world.read()
        feet = sc.robot.foot_positions(st.q)
        for k, (x, z) in enumerate(np.asarray(feet)):
            if x > STEP_X + 0.02 and st.foot_forces[k][1] > 1.0:
                on_step.append(float(st.foot_forces[k][1]))
    return sc.summary(), on_step


@pytest.mark.slow  # ≥ 10 s on 2 cores: `make test-all`
def test_the_trot_crosses_a_box_added_with_pybullet_as_it_crosses_the_terrain_step():
    box, felt = _run(box=True)
    ref, _ = _run(box=False)
    assert not box["fell"], box["fall_reason"]
    assert len(felt) > 100 and max(felt) > 20.0  # the feet on the box carry the robot
    assert box["distance_m"] > STEP_X + 1.0  # it crossed (it stalled at the box with the ground-only contacts)
    assert box["mean_speed"] == pytest.approx(ref["mean_speed"], rel=0.05)


def test_friction_sign_probe_of_a_box_matches_the_terrains():
    """A sphere on a box: the terrain's probe (its boxes) and the shape probe agree (Bullet swaps the pair)."""
    assert _shape_friction_sign(pb.GEOM_BOX, (1.0, 1.0, 0.1), "") == -1.0
    assert _shape_friction_sign(pb.GEOM_PLANE, (0.0, 0.0, 1.0), "") == 1.0
    assert _shape_friction_sign(pb.GEOM_HEIGHTFIELD, (1.0, 1.0, 1.0), "") == 1.0  # not rebuilt: the normal only
