"""`objnav bench replay`: real-time factors of replay, measured in one run."""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

from objnav.episode import EpisodeConfig
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import run_episode
from replay.batch import verify_many
from replay.engine import replay_log
from replay.modes import Nodes
from replay.reader import LogReader

TARGET_POLICY_RTF = 200.0
TARGET_FULL_RTF = 5.0
TARGET_SPEEDUP = 1.7


@dataclass
class ReplayBenchResult:
    sim_seconds: float
    policy_s: float
    full_s: float
    batch_logs: int
    one_worker_s: float
    two_workers_s: float

    @property
    def policy_rtf(self) -> float:
        return self.sim_seconds / self.policy_s

    @property
    def full_rtf(self) -> float:
        return self.sim_seconds / self.full_s

    @property
    def speedup(self) -> float:
        return self.one_worker_s / self.two_workers_s

    @property
    def targets_met(self) -> bool:
        return (self.policy_rtf >= TARGET_POLICY_RTF and self.full_rtf >= TARGET_FULL_RTF
                and self.speedup >= TARGET_SPEEDUP)

    def report(self) -> str:
        ok = {True: "ok", False: "MISSED"}
        return "\n".join([
            f"objnav bench replay: a {self.sim_seconds:.0f} s random-search episode, 320x240, "
            "camera 5 Hz",
            "",
            "| replay | wall s | real-time factor |",
            "|---|---|---|",
            f"| policy only (logged detections) | {self.policy_s:.2f} | {self.policy_rtf:.0f}x |",
            f"| full (oracle detection, SLAM, mapping, policy, planning) | {self.full_s:.2f} | "
            f"{self.full_rtf:.0f}x |",
            "",
            f"batch of {self.batch_logs} logs, --verify: 1 worker {self.one_worker_s:.1f} s, "
            f"2 workers {self.two_workers_s:.1f} s (speed-up {self.speedup:.2f}x)",
            "",
            "targets:",
            f"  policy-only >= {TARGET_POLICY_RTF:.0f}x: {self.policy_rtf:.0f}x "
            f"{ok[self.policy_rtf >= TARGET_POLICY_RTF]}",
            f"  full >= {TARGET_FULL_RTF:.0f}x: {self.full_rtf:.0f}x "
            f"{ok[self.full_rtf >= TARGET_FULL_RTF]}",
            f"  2 workers >= {TARGET_SPEEDUP}x faster than 1: {self.speedup:.2f}x "
            f"{ok[self.speedup >= TARGET_SPEEDUP]}",
        ])


def run_replay_bench(sim_seconds: float = 60.0, batch_logs: int = 4,
                     directory: Path | None = None) -> ReplayBenchResult:
    with tempfile.TemporaryDirectory(prefix="objnav-bench-replay-", dir=directory) as tmp:
        logs = []
        for seed in range(batch_logs):
            path = Path(tmp) / f"episode-{seed}.mcap"
            config = EpisodeConfig(seed=seed, max_time_s=sim_seconds,
                                   camera=replace(CameraConfig(), width=320, height=240))
            with LogWriter(path) as writer:
                run_episode(config, writer)
            logs.append(path)
        with LogReader(logs[0]) as reader:
            duration = (reader.index.end_ns - reader.index.start_ns) / 1e9
            start = time.perf_counter()
            replay_log(reader, nodes=Nodes.POLICY)
            policy_s = time.perf_counter() - start
            start = time.perf_counter()
            replay_log(reader)
            full_s = time.perf_counter() - start
        start = time.perf_counter()
        verify_many(logs, workers=1)
        one = time.perf_counter() - start
        start = time.perf_counter()
        verify_many(logs, workers=2)
        two = time.perf_counter() - start
    return ReplayBenchResult(duration, policy_s, full_s, batch_logs, one, two)
