"""/clock in sim logs: one message a control step, the log time itself, from the fixed epoch."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

from objnav.episode import EpisodeConfig
from objnav.messages import Topic
from objnav.messages.convert import time_from_msg
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import EPOCH_NS, run_episode
from replay.engine import replay_log
from replay.reader import LogReader
from replay.verify import verify


def test_a_sim_log_has_a_monotonic_clock_at_the_control_rate(tmp_path: Path) -> None:
    path = tmp_path / "clock.mcap"
    config = EpisodeConfig(seed=1, max_time_s=2.0, control_rate_hz=10.0,
                           camera=CameraConfig(width=64, height=48))
    with LogWriter(path) as writer:
        run_episode(config, writer)
    with LogReader(path) as reader:
        types = {t.topic: t.msgtype for t in reader.topics()}
        clock = [(m.log_time_ns, time_from_msg(m.message.clock))
                 for m in reader.messages([Topic.CLOCK])]
        odom = [m.log_time_ns for m in reader.messages([Topic.ODOM])]
        assert verify(reader, replay_log(reader)).identical  # the brain ignores /clock
    assert types[Topic.CLOCK] == "rosgraph_msgs/msg/Clock"
    assert [stamp for stamp, _ in clock] == [sim for _, sim in clock] == odom
    assert clock[0][1] == EPOCH_NS and len(clock) == 21
    assert all(b - a == 100_000_000 for (a, _), (b, _) in pairwise(clock))
