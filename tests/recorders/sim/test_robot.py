from __future__ import annotations

import math

import numpy as np
import pytest

from objnav.messages.convert import Velocity
from objnav.world.geometry import Rect
from objnav.world.robot import PlanarPose, RobotConfig
from recorders.sim.robot import Robot

WALL = Rect(3.0, 0.0, 0.1, 10.0)  # inner face at x = 2.95


@pytest.mark.parametrize("dt", [0.01, 0.1, 1.0, 30.0])
def test_full_speed_into_a_wall_stops_at_contact(dt: float) -> None:
    robot = Robot(RobotConfig(), PlanarPose(0.0, 0.0, 0.0), [WALL], np.random.default_rng(0))
    for _ in range(int(40 / dt) + 1):
        robot.step(Velocity(10.0, 0.0), dt)  # asks for far more than the limit
    assert robot.pose.x < 2.95 - 0.18 + 1e-9  # never inside the wall, nor through it
    assert robot.pose.x > 2.95 - 0.18 - 0.011  # and stopped at contact
    assert robot.bumped


def test_limits_are_enforced() -> None:
    robot = Robot(RobotConfig(), PlanarPose(0.0, 0.0, 0.0), [], np.random.default_rng(0))
    robot.step(Velocity(1.0, 5.0), 1.0)
    assert robot.distance_travelled == pytest.approx(0.26)
    assert robot.velocity.angular == pytest.approx(1.82)


def test_odometry_drifts_reproducibly() -> None:
    def drive(seed: int) -> tuple[PlanarPose, PlanarPose]:
        robot = Robot(RobotConfig(), PlanarPose(1.0, 1.0, 0.5), [], np.random.default_rng(seed))
        for step in range(300):
            robot.step(Velocity(0.2, 0.3 if step % 50 < 25 else -0.3), 0.1)
        return robot.pose, robot.odom

    truth, odom = drive(4)
    assert drive(4) == (truth, odom)
    assert drive(5)[1] != odom
    travelled = math.hypot(truth.x - 1.0, truth.y - 1.0)
    # odometry starts at the origin of its own frame; compare displacements
    assert math.hypot(odom.x, odom.y) == pytest.approx(travelled, rel=0.1)
    assert math.hypot(odom.x, odom.y) != pytest.approx(travelled, rel=1e-6)


def _drift(config: RobotConfig, seed: int = 7) -> float:
    """How far the odometry's end point is from the truth's (both from the start pose)."""
    start = PlanarPose(0.0, 0.0, 0.0)
    robot = Robot(config, start, [], np.random.default_rng(seed))
    for step in range(600):
        robot.step(Velocity(0.2, 0.4 if step % 60 < 30 else -0.4), 0.1)
    return math.hypot(robot.odom.x - robot.pose.x, robot.odom.y - robot.pose.y)


def test_the_odometry_error_scale_multiplies_the_drift_and_one_is_todays() -> None:
    today = _drift(RobotConfig())
    assert _drift(RobotConfig(odom_error_scale=1.0)) == today  # to the bit
    # Without errors only the integration's own (one step against the motion's substeps).
    assert _drift(RobotConfig(odom_error_scale=0.0)) < 0.1 * today
    tripled = _drift(RobotConfig(odom_error_scale=3.0))
    assert tripled == _drift(RobotConfig(odom_error_scale=3.0))  # seeded
    # The same draws, each error three times as large: the drift grows about as much.
    assert 2.0 * today < tripled < 4.5 * today
    with pytest.raises(ValueError, match="not negative"):
        RobotConfig(odom_error_scale=-1.0)
