"""`objnav bench sim`: real-time factor of simulation + oracle detection + recording, per stage.

The target rows run the brain on the wheel odometry, so that they measure the simulator loop;
one more row runs the full brain (SLAM and mapping too), whose own costs `objnav bench slam`
breaks down.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

from objnav.episode import EpisodeConfig, Localisation
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import EpisodeResult, run_episode

TARGET_RTF = 10.0
# With SLAM and mapping, the brain may cost at most this share of what rendering costs.
TARGET_BRAIN_PER_RENDER = 0.5


@dataclass(frozen=True)
class SimBenchConfig:
    sim_seconds: float = 60.0
    camera_rate_hz: float = 5.0
    seed: int = 0
    resolutions: tuple[tuple[int, int], ...] = ((320, 240), (640, 480))
    directory: Path | None = None


@dataclass
class SimBenchRow:
    width: int
    height: int
    result: EpisodeResult
    log_bytes: int
    full_brain: bool = False

    @property
    def brain_per_render(self) -> float:
        cpu = self.result.stage_cpu_s
        return cpu["brain"] / cpu["render"] if cpu["render"] > 0 else math.inf

    @property
    def label(self) -> str:
        return f"{self.width}x{self.height}" + (" + SLAM + mapping" if self.full_brain else "")


@dataclass
class SimBenchResult:
    config: SimBenchConfig
    rows: list[SimBenchRow] = field(default_factory=list)

    @property
    def default_rtf(self) -> float:
        return self.rows[0].result.real_time_factor

    @property
    def target_met(self) -> bool:
        return self.default_rtf >= TARGET_RTF

    @property
    def full_brain_per_render(self) -> float | None:
        """CPU seconds of the brain per CPU second of rendering, in the SLAM + mapping row."""
        full = [row for row in self.rows if row.full_brain]
        return full[0].brain_per_render if full else None

    def report(self) -> str:
        c = self.config
        lines = [
            f"objnav bench sim: apartment, random search, {c.sim_seconds:.0f} sim s, camera "
            f"{c.camera_rate_hz:g} Hz, control 10 Hz, one process (one core); stage shares "
            "and brain/render in CPU seconds of the process (robust to other load), real-time "
            "factor in wall and in CPU seconds",
            "",
            "| resolution | real-time factor | per CPU s | wall s | CPU s | render | brain "
            "| record | robot | other | brain/render | log MB/sim s |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for row in self.rows:
            r = row.result
            stages = r.stage_cpu_s
            cpu = max(r.cpu_s, 1e-9)
            other = max(0.0, cpu - sum(stages.values()))
            share = {k: v / cpu for k, v in stages.items()}
            lines.append(
                f"| {row.label} | {r.real_time_factor:.1f}x | {r.time_s / cpu:.1f}x | "
                f"{r.wall_s:.1f} | {r.cpu_s:.1f} | "
                f"{share['render']:.0%} | {share['brain']:.0%} | {share['record']:.0%} | "
                f"{share['physics']:.0%} | {other / cpu:.0%} | {row.brain_per_render:.2f} | "
                f"{row.log_bytes / 1e6 / r.time_s:.2f} |")
        verdict = "ok" if self.target_met else "MISSED"
        lines += ["", f"target: >= {TARGET_RTF:.0f}x real time at "
                      f"{self.rows[0].width}x{self.rows[0].height}: {self.default_rtf:.1f}x {verdict}"]
        ratio = self.full_brain_per_render
        if ratio is not None:
            verdict = "ok" if ratio <= TARGET_BRAIN_PER_RENDER else "MISSED"
            lines.append(f"target: brain <= {TARGET_BRAIN_PER_RENDER:g} x render with SLAM and "
                         f"mapping at {self.rows[0].width}x{self.rows[0].height}: "
                         f"{ratio:.2f} x {verdict}")
        return "\n".join(lines)


def run_sim_bench(config: SimBenchConfig) -> SimBenchResult:
    result = SimBenchResult(config)
    with tempfile.TemporaryDirectory(prefix="objnav-bench-sim-", dir=config.directory) as tmp:
        runs = [(w, h, False) for w, h in config.resolutions] + [(*config.resolutions[0], True)]
        for width, height, full in runs:
            episode = EpisodeConfig(seed=config.seed, max_time_s=config.sim_seconds,
                                    camera_rate_hz=config.camera_rate_hz,
                                    camera=replace(CameraConfig(), width=width, height=height),
                                    localisation=Localisation.SLAM if full else Localisation.ODOMETRY,
                                    mapping=full)
            path = Path(tmp) / f"{width}x{height}{'-full' if full else ''}.mcap"
            with LogWriter(path) as writer:
                outcome = run_episode(episode, writer)
            result.rows.append(SimBenchRow(width, height, outcome, path.stat().st_size, full))
    return result
