"""`objnav bench …`: benchmarks that print ratios measured in one run."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from objnav.cli import format as fmt
from objnav.cli import slam_bench
from objnav.cli.args import (
    Commands,
    add_json_argument,
    bounded_int,
    duration,
    positive_float,
    rate,
    seed,
    target_list,
    workers,
)
from objnav.cli.sim import add_setting_arguments, setting, settings_of

if TYPE_CHECKING:
    from collections.abc import Sequence

    from bench.navigation import Variant

# The settings bench nav gives each episode itself, with the flags that set them.
NAV_RESERVED = {"scene": "--scenes", "target": "--targets", "strategy": "--strategies",
                "seed": "--trials", "max_time_s": "--max-time"}


def register(commands: Commands) -> None:
    parser = commands.add_parser("bench", help="measure speed against baselines")
    suites = parser.add_subparsers(dest="suite", metavar="SUITE", parser_class=type(parser))
    suites.required = True
    log = suites.add_parser(
        "log", help="log writer and reader: throughput, CPU, seek latency",
        description="Records synthetic 640x480 RGB-D at 30 Hz plus small topics and compares, "
                    "in the same run, objnav's writer with the bare mcap Writer and a raw "
                    "file write; then read throughput and seek latency in a large log.")
    log.add_argument("--seconds", type=positive_float, default=10.0, metavar="S",
                     help="seconds of the 30 Hz stream per write measurement")
    log.add_argument("--seek-log-mb", type=bounded_int(1, 1024**2), default=1024, metavar="MB",
                     help="size of the log for the seek test")
    log.add_argument("--seeks", type=bounded_int(1, 10**6), default=50, metavar="N",
                     help="random seeks timed in the large log")
    log.add_argument("--dir", type=Path, default=None, metavar="DIR",
                     help="where to write the temporary logs (default: the system temp dir)")
    log.add_argument("--seed", type=seed, default=0, help="seed of the synthetic frames")
    log.set_defaults(run=run_log)

    sim = suites.add_parser(
        "sim", help="simulator: real-time factor and the share of each stage",
        description="Runs a random-search episode in the apartment with recording, at 320x240 "
                    "and 640x480, and prints the real-time factor with the share of rendering, "
                    "the brain (oracle detection and policy), recording and robot motion.")
    sim.add_argument("--sim-seconds", type=duration, default=60.0, metavar="S",
                     help="sim seconds of each measured episode")
    sim.add_argument("--camera-rate", type=rate, default=5.0, metavar="HZ",
                     help="RGB-D frames a second of sim time")
    sim.add_argument("--seed", type=seed, default=0, help="the episodes' seed")
    sim.add_argument("--dir", type=Path, default=None, metavar="DIR",
                     help="keep the recorded logs here (default: a temporary folder)")
    sim.set_defaults(run=run_sim)

    model = suites.add_parser(
        "model", help="skip-gram training throughput and incremental update",
        description="Trains gensim skip-gram on a synthetic corpus of 1M sentences of 8 words "
                    "(5 epochs, one worker), the paper-exact torch trainer on a part of it, and "
                    "times an incremental update of 1k sentences against a full retrain.")
    model.add_argument("--sentences", type=bounded_int(1, 10**7), default=1_000_000,
                       help="sentences of the synthetic corpus gensim trains on")
    model.add_argument("--epochs", type=bounded_int(1, 1000), default=5,
                       help="passes over the corpus")
    model.add_argument("--torch-sentences", type=bounded_int(1, 10**6), default=20_000,
                       help="sentences the torch trainer is timed on")
    model.add_argument("--update-sentences", type=bounded_int(1, 10**6), default=1_000,
                       help="sentences of the incremental update")
    model.set_defaults(run=run_model)

    slam_bench.register(suites)
    replay = suites.add_parser(
        "replay", help="real-time factors of replay and the batch speed-up",
        description="Records a few episodes, then times a policy-only replay, a full replay and "
                    "a batch --verify on 1 and 2 workers.")
    replay.add_argument("--sim-seconds", type=duration, default=60.0, metavar="S",
                        help="sim seconds of each recorded episode")
    replay.add_argument("--logs", type=bounded_int(1, 100), default=4, metavar="N",
                        help="episodes recorded for the batch")
    replay.add_argument("--dir", type=Path, default=None, metavar="DIR",
                        help="keep the recorded logs here (default: a temporary folder)")
    replay.set_defaults(run=run_replay)

    nav = suites.add_parser(
        "nav", help="the paper's Table 2: strategies x targets over seeded trials",
        description="Runs every strategy on every target for --trials seeded random starts "
                    "(300 s limit, 1 m success), records each episode as a log in --out-dir, "
                    "evaluates it from the log, and prints a Table-2-style markdown table (mean "
                    "time, mean distance, success, SPL, SoftSPL, failure causes) next to the "
                    "paper's numbers, a summary per strategy and whether the paper's claims "
                    "hold: semantic succeeds in every trial for each target, its mean time is at "
                    "most half of traversal's for each target, and semantic-frontier beats "
                    "semantic on SPL. A PNG of the trajectories per strategy goes to --out-dir. "
                    "Episodes run on --workers processes, or as Ray tasks (--engine ray: the "
                    "cluster RAY_ADDRESS names, else a local one of --workers CPUs; on a cluster "
                    "--out-dir must be a folder every node sees), with the same rows either way. "
                    "With --variant or --loops every episode runs once per variant from the "
                    "same start, its logs and pictures in --out-dir/NAME, and the report adds "
                    "the variants side by side per strategy and whether the first one's success "
                    "and SPL are no lower than each other's.")
    nav.add_argument("--strategies", default="random,traversal,semantic,semantic-frontier,oracle",
                     metavar="A,B", help="comma-separated strategies")
    nav.add_argument("--targets", type=target_list, default="cup,keyboard,teddy bear,mouse",
                     metavar="A,B", help="comma-separated COCO classes")
    nav.add_argument("--scenes", default="apartment", metavar="S",
                     help="apartment, generated:K (K generated apartments the model never saw, "
                          "seeds 3000.. or from --seed), or comma-separated scene names or paths")
    nav.add_argument("--seed", type=seed, default=None, metavar="S",
                     help="with --scenes generated:K: the apartments of seeds S..S+K-1 (not "
                          "the default model's training seeds; default: 3000)")
    nav.add_argument("--trials", type=bounded_int(1, 10_000), default=10, metavar="N",
                     help="seeded random starts per strategy, target and scene")
    nav.add_argument("--max-time", type=duration, default=300.0, metavar="S",
                     help="episode limit in sim seconds (a timeout counts this time)")
    add_setting_arguments(nav, NAV_RESERVED)
    nav.add_argument("--variant", type=variant, action=_AddVariants, default=[], dest="variants",
                     metavar="NAME:KEY=VALUE,...",
                     help="run every episode once more from the same start with these settings "
                          "after the common --set ones (repeatable; NAME labels its rows and its "
                          "folder in --out-dir, e.g. odometry:policy_on_map=false); the report "
                          "sets the variants side by side and says whether the first one's "
                          "success and SPL are no lower than each other's")
    nav.add_argument("--loops", type=loops, action=_AddVariants, dest="variants",
                     metavar="map,odometry|both",
                     help="the policy on the map and on the wheel odometry as variants: map is "
                          "map:policy_on_map=true, odometry is odometry:policy_on_map=false, "
                          "both is map,odometry")
    nav.add_argument("--workers", type=workers, default=os.cpu_count() or 1, metavar="N",
                     help="processes for the episodes, never more than there are episodes "
                          "(default: the number of CPUs)")
    from replay.modes import RAY_EXTRA, BatchEngine

    nav.add_argument("--engine", type=BatchEngine, choices=list(BatchEngine),
                     default=BatchEngine.PROCESS,
                     help=f"process, or ray (the optional extra {RAY_EXTRA})")
    nav.add_argument("--out-dir", type=Path, default=Path("runs/bench-nav"), metavar="DIR",
                     help="where the episodes' logs and the trajectory pictures go")
    nav.add_argument("--csv", type=Path, default=None, metavar="FILE",
                     help="one row per episode (strategy, target, trial, success, time, ...)")
    nav.add_argument("--parquet", type=Path, default=None, metavar="FILE",
                     help="the same rows as Parquet")
    nav.add_argument("--force", action="store_true",
                     help="overwrite --csv / --parquet files and the logs and pictures already "
                          "in --out-dir")
    nav.add_argument("--resume", action="store_true",
                     help="evaluate the episodes whose log in --out-dir is whole and was "
                          "recorded with the same configuration instead of running them again "
                          "(and record the others again, replacing their logs)")
    add_json_argument(nav, "the per-episode rows and the verdicts")
    nav.set_defaults(run=run_nav)


def variant(value: str) -> Variant:
    """--variant NAME:KEY=VALUE[,KEY=VALUE...] (NAME alone or NAME: adds no settings), each
    setting checked as --set's."""
    from bench.navigation import Variant, variant_name_problem

    name, _, rest = value.partition(":")
    problem = variant_name_problem(name.strip())
    if problem is not None:
        raise argparse.ArgumentTypeError(f"{value!r}: {problem}")
    settings = []
    for part in rest.split(",") if rest.strip() else []:
        key, text = setting(part)
        flag = NAV_RESERVED.get(key.partition(".")[0])
        if flag is not None:
            raise argparse.ArgumentTypeError(f"{value!r}: {key}: set by {flag}, not --variant")
        settings.append((key, text))
    return Variant(name.strip(), tuple(settings))


variant.__name__ = "NAME:KEY=VALUE"


def loops(value: str) -> tuple[Variant, ...]:
    from bench.navigation import parse_loops
    from replay.errors import ReplayError

    try:
        return parse_loops(value)
    except ReplayError as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix("--loops: ")) from None


class _AddVariants(argparse.Action):
    """--variant and --loops add to one list, in the order given; a name only once."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: str | Sequence[Any] | None, option_string: str | None = None) -> None:
        given = list(getattr(namespace, self.dest, None) or [])
        for new in values if isinstance(values, tuple) else (values,):
            if any(new.name == old.name for old in given):
                raise argparse.ArgumentError(self, f"variant {new.name!r} given twice")
            given.append(new)
        setattr(namespace, self.dest, given)


def run_log(args: argparse.Namespace) -> int:
    from bench.log_speed import LogBenchConfig, run_log_bench

    result = run_log_bench(LogBenchConfig(seconds=args.seconds, seek_log_mb=args.seek_log_mb,
                                          seeks=args.seeks, directory=args.dir, seed=args.seed))
    print(result.report())
    return 0 if result.targets_met else 1


def run_sim(args: argparse.Namespace) -> int:
    from recorders.sim.speed import SimBenchConfig, run_sim_bench

    result = run_sim_bench(SimBenchConfig(sim_seconds=args.sim_seconds,
                                          camera_rate_hz=args.camera_rate, seed=args.seed,
                                          directory=args.dir))
    print(result.report())
    return 0 if result.target_met else 1


def run_model(args: argparse.Namespace) -> int:
    from objnav.semantic.training_speed import run_model_bench

    result = run_model_bench(args.sentences, args.epochs, args.torch_sentences,
                             args.update_sentences)
    print(result.report())
    return 0 if result.targets_met else 1


def run_replay(args: argparse.Namespace) -> int:
    from bench.replay_speed import run_replay_bench

    result = run_replay_bench(args.sim_seconds, args.logs, args.dir)
    print(result.report())
    return 0 if result.targets_met else 1


def run_nav(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from bench.navigation import (
        NavBenchConfig,
        all_verdicts,
        comparisons,
        describe_settings,
        parse_list,
        parse_scenes,
        plan_trials,
        report,
        run_nav_bench,
        write_csv,
        write_parquet,
    )
    from bench.paired import paired_differences
    from objnav.outputs import check_outputs

    config = NavBenchConfig(
        strategies=parse_list(args.strategies, "--strategies"),
        targets=parse_list(args.targets, "--targets"), trials=args.trials,
        out_dir=args.out_dir, workers=args.workers, max_time_s=args.max_time,
        scenes=parse_scenes(args.scenes, args.seed), resume=args.resume, overwrite=args.force,
        engine=args.engine, settings=settings_of(args), variants=tuple(args.variants))
    # Before hours of episodes, not after (the logs and pictures in --out-dir are checked once
    # --resume has found the episodes it reuses).
    check_outputs([args.csv, args.parquet], overwrite=args.force)
    jobs, skipped = plan_trials(config)
    if not args.json:
        for left_out in skipped:
            print(left_out.line())
    with tqdm(total=len(jobs), unit="episode", leave=False, disable=None) as bar:
        outcome = run_nav_bench(config, bar.update)
    if args.csv is not None:
        write_csv(outcome.results, args.csv, overwrite=args.force)
    if args.parquet is not None:
        write_parquet(outcome.results, args.parquet, overwrite=args.force)
    if args.json:
        document: dict[str, object] = {
            "rows": [r.row() for r in outcome.results],
            "skipped": [left_out.to_json() for left_out in skipped],
            "resumed": outcome.resumed, "settings": [f"{k}={v}" for k, v in config.settings],
            "verdicts": all_verdicts(outcome.results, args.max_time),
            "csv": args.csv, "parquet": args.parquet, "figures": outcome.figures,
            "out_dir": args.out_dir}
        if config.variants:
            document["variants"] = [{"name": v.name, "settings": describe_settings(v.settings)}
                                    for v in config.variants]
            document["comparison"] = [c.to_json() for c in comparisons(outcome.results)]
            document["paired"] = [d.to_json() for d in paired_differences(outcome.results)]
        fmt.print_json(document)
        return 0
    if outcome.resumed:
        print(f"{outcome.resumed} of {len(jobs)} episodes evaluated from their logs in "
              f"{args.out_dir} (--resume)")
        print()
    print(report(outcome.results, args.max_time), end="")
    for rows in (args.csv, args.parquet):
        if rows is not None:
            print(f"rows: {rows}")
    for figure in outcome.figures:
        print(f"trajectories: {figure}")
    print(f"logs: {args.out_dir}")
    return 0
