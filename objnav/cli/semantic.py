"""`objnav corpus …` and `objnav model …`: corpora, skip-gram training, the association model."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import IO, TYPE_CHECKING

from objnav.cli import format as fmt
from objnav.cli.args import (
    Commands,
    add_json_argument,
    bounded_int,
    finite_float,
    positive_int,
    seed,
    target_class,
)
from objnav.semantic.recipe import (
    AUTO_EPOCH_WORDS,
    DEFAULT_FIRST_SCENE,
    DEFAULT_MIN_COUNT,
    DEFAULT_SCENES,
    DEFAULT_VIEWS,
    HELD_OUT_FIRST_SCENE,
    HELD_OUT_SEED,
    HELD_OUT_VIEWS,
    MIN_AUTO_EPOCHS,
    auto_epochs,
    default_min_count,
)

if TYPE_CHECKING:
    from objnav.semantic.corpus import Corpus, ImageObjects
    from objnav.semantic.importers import ImportReport
    from objnav.semantic.model import SemanticModel
    from objnav.semantic.training import TrainingParams

# Generated scenes and views per scene a corpus may ask for (each view is a render).
MAX_SCENES = 10_000
MAX_VIEWS = 100_000


def _add_sources(parser: argparse.ArgumentParser, *, logs: bool, corpus: bool) -> None:
    group = parser.add_argument_group("where the images come from (one of)")
    group.add_argument("--coco", type=Path, metavar="FILE", help="COCO instances JSON")
    group.add_argument("--voc", type=Path, metavar="DIR", help="folder of Pascal VOC XML files")
    group.add_argument("--yolo", type=Path, metavar="DIR", help="folder of YOLO txt labels")
    group.add_argument("--names", type=Path, metavar="FILE", help="class names for --yolo")
    if corpus:
        group.add_argument("--corpus", type=Path, metavar="FILE", help="a corpus .parquet")
    if logs:
        group.add_argument("logs", nargs="*", type=Path, metavar="LOG",
                           help="objnav logs: their saved-on-turn frames (/corpus/frame)")
        group.add_argument("--redetect", action="store_true",
                           help="re-detect saved frames from the logged instance masks")
        group.add_argument("--sim", type=bounded_int(1, MAX_SCENES), default=None, metavar="N",
                           help="random views (60 each) of N generated apartments held out "
                                "from the default model's (seeds 2000 ..)")


def _add_filters(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--min-count", type=positive_int, default=None, metavar="N",
                        help="drop classes seen fewer than N times (default: 300 for 3000 "
                             "images or more, as the paper; 1%% of the images, at least 2, below)")
    parser.add_argument("--place", default=None, metavar="TYPE",
                        help="keep one place type (kitchen, office, ...)")


def _images(args: argparse.Namespace) -> tuple[list[ImageObjects] | None, ImportReport]:
    from objnav.semantic.errors import SemanticError
    from objnav.semantic.importers import ImportReport, load_coco, load_voc, load_yolo

    chosen = [name for name in ("coco", "voc", "yolo", "sim")
              if getattr(args, name, None) is not None]
    logs = list(getattr(args, "logs", []) or [])
    corpus = getattr(args, "corpus", None)
    count = len(chosen) + (1 if logs else 0) + (1 if corpus else 0)
    if count != 1:
        raise SemanticError("give exactly one source: --coco, --voc, --yolo (with --names)"
                            + (", --corpus" if hasattr(args, "corpus") else "")
                            + (" or logs" if hasattr(args, "logs") else ""))
    report = ImportReport()
    if args.coco is not None:
        images = load_coco(args.coco, report)
    elif args.voc is not None:
        images = load_voc(args.voc, report)
    elif args.yolo is not None:
        if args.names is None:
            raise SemanticError(f"{args.yolo}: --yolo needs --names FILE (one class per line)")
        images = load_yolo(args.yolo, args.names, report)
    elif getattr(args, "sim", None) is not None:
        images = _sim_views(range(HELD_OUT_FIRST_SCENE, HELD_OUT_FIRST_SCENE + args.sim),
                            HELD_OUT_VIEWS, HELD_OUT_SEED)
        report.images = len(images)
        report.objects = sum(len(i.objects) for i in images)
    elif logs:
        from replay.corpus_frames import saved_images

        images = saved_images(logs, redetect=args.redetect)
        report.images = len(images)
        report.objects = sum(len(i.objects) for i in images)
    else:
        return None, report
    return images, report


def _inputs(args: argparse.Namespace) -> list[Path | None]:
    """Every file the command reads (an output may be none of them)."""
    named = [getattr(args, key, None) for key in ("coco", "voc", "yolo", "names", "corpus",
                                                  "base_corpus")]
    return [*(Path(p) for p in named if p is not None),
            *(_model_file(getattr(args, key, None)) for key in ("base", "model")),
            *(Path(p) for p in getattr(args, "logs", None) or [])]


def _model_file(name: str | None) -> Path | None:
    from objnav.errors import ObjnavError
    from objnav.semantic.paper import resolve_model

    if name is None:
        return None
    try:
        return resolve_model(name)
    except ObjnavError:  # reported when the model is loaded
        return None


def _check_output(args: argparse.Namespace, path: Path | None) -> None:
    """The output refused now, before images are read or a model trained, not after."""
    from objnav.outputs import check_output

    if path is not None:
        check_output(path, overwrite=args.force, inputs=_inputs(args))


def _corpus(args: argparse.Namespace) -> tuple[Corpus, ImportReport, int]:
    from objnav.semantic.corpus import Corpus
    from objnav.semantic.errors import SemanticError

    images, report = _images(args)
    if images is None:
        corpus = Corpus.read_parquet(args.corpus)
        min_count = args.min_count or 1
    else:
        corpus = Corpus.from_images(images)
        min_count = args.min_count or default_min_count(report.images)
    filtered = corpus.filtered(min_count=min_count, place_type=args.place)
    if args.place and not len(filtered):
        places = sorted({s.place_type for s in corpus.sentences if s.place_type})
        raise SemanticError(f"no sentences of place type {args.place!r} (the images carry "
                            f"{', '.join(places) if places else 'no place types'})")
    return filtered, report, min_count


def register_corpus(commands: Commands) -> None:
    parser = commands.add_parser("corpus", help="build sentence corpora from images or logs")
    tools = parser.add_subparsers(dest="corpus_command", metavar="TOOL", parser_class=type(parser))
    tools.required = True
    build = tools.add_parser(
        "build", help="the paper's sentences from annotations or logs, as Parquet",
        description="For each object of each image, all objects of the image ranked by "
                    "box-centre distance, itself first (the paper's Table 1); one row per "
                    "sentence with its provenance (source, image id, log time, place type).")
    _add_sources(build, logs=True, corpus=False)
    _add_filters(build)
    build.add_argument("-o", "--output", type=Path, required=True, metavar="FILE",
                       help="the corpus .parquet to write")
    build.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    build.set_defaults(run=run_corpus_build)
    sim = tools.add_parser(
        "sim", help="a corpus of random views in generated apartments (oracle detections)")
    sim.add_argument("--scenes", type=bounded_int(1, MAX_SCENES), default=20, metavar="N",
                     help="generated scenes, seeds --first-scene .. --first-scene+N-1")
    sim.add_argument("--first-scene", type=seed, default=1000, metavar="SEED",
                     help="the first generated scene's seed")
    sim.add_argument("--views", type=bounded_int(1, MAX_VIEWS), default=60, metavar="N",
                     help="random views per scene")
    sim.add_argument("--seed", type=seed, default=0, help="seed of the views")
    sim.add_argument("-o", "--output", type=Path, required=True, metavar="FILE",
                     help="the corpus .parquet to write")
    sim.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    sim.set_defaults(run=run_corpus_sim)


def run_corpus_build(args: argparse.Namespace) -> int:
    _check_output(args, args.output)
    corpus, report, min_count = _corpus(args)
    corpus.write_parquet(args.output, overwrite=args.force, inputs=_inputs(args))
    print(f"{args.output}: {len(corpus)} sentences, {len(corpus.classes())} classes "
          f"(min count {min_count}); read {report.line()}")
    return 0


def _sim_views(seeds: range, views: int, seed: int) -> list[ImageObjects]:
    """Random views of generated scenes, with a progress bar."""
    from tqdm import tqdm

    from recorders.sim.corpus import render_views

    with tqdm(total=len(seeds) * views, unit="view", leave=False, disable=None) as bar:
        return render_views(seeds, views, seed, progress=bar.update)


def run_corpus_sim(args: argparse.Namespace) -> int:
    from objnav.semantic.corpus import Corpus

    _check_output(args, args.output)
    images = _sim_views(range(args.first_scene, args.first_scene + args.scenes), args.views,
                        args.seed)
    corpus = Corpus.from_images(images)
    corpus.write_parquet(args.output, overwrite=args.force)
    print(f"{args.output}: {len(corpus)} sentences from {len(images)} views of "
          f"{args.scenes} generated scenes, {len(corpus.classes())} classes")
    return 0


def _add_training(parser: argparse.ArgumentParser) -> None:
    from objnav.semantic.training import Measure, Trainer, TrainingParams

    defaults = TrainingParams()
    group = parser.add_argument_group("training")
    group.add_argument("--trainer", type=Trainer, choices=list(Trainer), default=Trainer.GENSIM,
                       help="gensim's skip-gram, or the paper-exact torch trainer (objnav[learn])")
    group.add_argument("--measure", type=Measure, choices=list(Measure), default=defaults.measure,
                       help="relatedness: 'context' (skip-gram's P(object near target)) or "
                            "'cosine' (the paper's cosine of class vectors)")
    group.add_argument("--vector-size", type=bounded_int(1, 4096), default=defaults.vector_size,
                       help="dimensions of the class vectors")
    group.add_argument("--window", type=bounded_int(1, 1000), default=defaults.skip_window,
                       help="skip_window: words taken on each side of a centre word")
    group.add_argument("--num-skips", type=bounded_int(1, 1000), default=defaults.num_skips,
                       help="pairs drawn per centre word (torch trainer)")
    group.add_argument("--negative", type=bounded_int(1, 1000), default=defaults.negative,
                       help="negative samples per pair")
    group.add_argument("--epochs", type=bounded_int(1, 100_000), default=None,
                       help=f"passes over the corpus (default: about {AUTO_EPOCH_WORDS:,} words "
                            f"of training, between {MIN_AUTO_EPOCHS} and {defaults.epochs} epochs)")
    group.add_argument("--sample", type=finite_float(0.0, 1.0), default=defaults.sample,
                       help="gensim's down-sampling of frequent words (0: off)")
    group.add_argument("--learning-rate", type=finite_float(0.0, 10.0, low_open=True),
                       default=defaults.learning_rate, help="the initial learning rate")
    group.add_argument("--seed", type=seed, default=defaults.seed, help="the training seed")


def _params(args: argparse.Namespace, corpus: Corpus) -> TrainingParams:
    from objnav.semantic.training import TrainingParams

    epochs = args.epochs or auto_epochs(corpus, TrainingParams().epochs)
    return TrainingParams(trainer=args.trainer, vector_size=args.vector_size,
                          skip_window=args.window, num_skips=args.num_skips,
                          negative=args.negative, epochs=epochs, sample=args.sample,
                          learning_rate=args.learning_rate, seed=args.seed,
                          measure=args.measure)


def register_model(commands: Commands) -> None:
    parser = commands.add_parser("model", help="train, update, show, evaluate and compare "
                                               "semantic association models")
    tools = parser.add_subparsers(dest="model_command", metavar="TOOL", parser_class=type(parser))
    tools.required = True

    build = tools.add_parser("build", help="train a model on a corpus or annotations")
    _add_sources(build, logs=False, corpus=True)
    _add_filters(build)
    _add_training(build)
    build.add_argument("--name", default=None, help="model name (default: the output's stem)")
    build.add_argument("-o", "--output", type=Path, required=True, metavar="FILE",
                       help="the model .json to write")
    build.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    build.set_defaults(run=run_model_build)

    rebuild = tools.add_parser(
        "rebuild", help="a model from the frames logs saved on turns: anew, or --from M",
        description="Reads /corpus/frame of the logs, builds sentences, then updates model M "
                    "incrementally (--from) or trains anew. With --from and --base-corpus, also "
                    "trains on the union and reports how far the update is from it.")
    rebuild.add_argument("logs", nargs="+", type=Path, metavar="LOG")
    rebuild.add_argument("--from", dest="base", default=None, metavar="MODEL",
                         help="update this model incrementally (default: train anew)")
    rebuild.add_argument("--base-corpus", type=Path, default=None, metavar="FILE",
                         help="the corpus MODEL was trained on: also train on the union and "
                              "report the distance")
    rebuild.add_argument("--redetect", action="store_true",
                         help="re-detect saved frames from the logged instance masks")
    _add_filters(rebuild)
    _add_training(rebuild)
    rebuild.add_argument("-o", "--output", type=Path, required=True, metavar="FILE",
                         help="the model .json to write")
    rebuild.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    rebuild.set_defaults(run=run_model_rebuild)

    show = tools.add_parser("show", help="the matrix as the paper prints it, and a heatmap")
    show.add_argument("model", metavar="MODEL", help="a model file or name (paper-office, ...)")
    show.add_argument("--png", type=Path, default=None, metavar="FILE",
                      help="also draw the matrix as a heatmap")
    show.add_argument("--classes", nargs="+", default=None, metavar="CLASS",
                      help="only these classes, in this order")
    show.add_argument("--force", action="store_true", help="overwrite the --png file")
    show.set_defaults(run=run_model_show)

    evaluate = tools.add_parser("eval", help="the paper's reliability test on annotated images")
    evaluate.add_argument("model", metavar="MODEL")
    _add_sources(evaluate, logs=True, corpus=False)
    evaluate.add_argument("--targets", nargs="+", type=target_class, default=None,
                          metavar="CLASS", help="only these targets (default: every target of "
                                                "the model)")
    add_json_argument(evaluate, "the evaluation")
    evaluate.add_argument("--png", type=Path, default=None, metavar="FILE",
                          help="also draw the results")
    evaluate.add_argument("--force", action="store_true", help="overwrite the --png file")
    evaluate.set_defaults(run=run_model_eval)

    default = tools.add_parser(
        "default", help="regenerate the default model (sim corpora of generated apartments)",
        description="Renders random views in generated apartments (never the evaluation "
                    "apartment), builds the corpus from oracle detections and trains the model "
                    "the robot uses out of the box. The same options give the same bytes; the "
                    "shipped datasets/models/default.json is `objnav model default -o "
                    "datasets/models/default.json --force`.")
    default.add_argument("--scenes", type=bounded_int(1, MAX_SCENES), default=DEFAULT_SCENES,
                         metavar="N", help="generated apartments the views are taken in")
    default.add_argument("--first-scene", type=seed, default=DEFAULT_FIRST_SCENE, metavar="SEED",
                         help="the first generated apartment's seed")
    default.add_argument("--views", type=bounded_int(1, MAX_VIEWS), default=DEFAULT_VIEWS,
                         metavar="N", help="random views per apartment")
    default.add_argument("--min-count", type=positive_int, default=DEFAULT_MIN_COUNT, metavar="N",
                         help="drop classes seen fewer than N times")
    _add_training(default)
    default.add_argument("-o", "--output", type=Path, required=True, metavar="FILE",
                         help="the model .json to write")
    default.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    default.set_defaults(run=run_model_default)

    compare = tools.add_parser("compare", help="per-row rank correlation and top-3 agreement")
    compare.add_argument("a", metavar="A")
    compare.add_argument("b", metavar="B")
    compare.set_defaults(run=run_model_compare)


def _train_model(corpus: Corpus, params: TrainingParams, name: str, place: str | None,
                 provenance: list[dict[str, object]]) -> SemanticModel:
    from objnav.semantic.model import SemanticModel
    from objnav.semantic.training import train

    state = train(corpus, params)
    return SemanticModel.from_state(
        name, state, params,
        {"sha256": corpus.sha256(), "sentences": len(corpus), "sources": corpus.sources()[:50]},
        provenance, place or "", corpus.place_shares())


def run_model_build(args: argparse.Namespace) -> int:
    _check_output(args, args.output)
    corpus, _, min_count = _corpus(args)
    params = _params(args, corpus)
    source = str(args.corpus or args.coco or args.voc or args.yolo)
    model = _train_model(corpus, params, args.name or args.output.stem, args.place,
                         [{"built_from": source, "min_count": min_count,
                           "sentences": len(corpus)}])
    model.save(args.output, overwrite=args.force, inputs=_inputs(args))
    print(f"{args.output}: {len(model.classes)} classes from {len(corpus)} sentences "
          f"({params.trainer.value}, {params.epochs} epochs)")
    return 0


def matrix_distance(a: SemanticModel, b: SemanticModel) -> float:
    """Mean absolute difference over the pairs both models know."""
    common = [c for c in a.classes if c in set(b.classes)]
    diffs = [abs(a.relatedness(t, o) - b.relatedness(t, o))
             for t in common for o in common if t != o]
    return sum(diffs) / len(diffs) if diffs else math.nan


def run_model_rebuild(args: argparse.Namespace) -> int:
    from objnav.semantic.corpus import Corpus
    from objnav.semantic.errors import SemanticError
    from objnav.semantic.model import SemanticModel
    from objnav.semantic.paper import load_model
    from objnav.semantic.training import update
    from replay.corpus_frames import saved_images

    _check_output(args, args.output)
    images = saved_images(args.logs, redetect=args.redetect)
    corpus = Corpus.from_images(images).filtered(min_count=args.min_count or 1,
                                                 place_type=args.place)
    params = _params(args, corpus)
    entry = {"rebuilt_from_logs": [str(p) for p in args.logs], "frames": len(images),
             "sentences": len(corpus)}
    if args.base is None:
        model = _train_model(corpus, params, args.output.stem, args.place, [entry])
        print(f"{args.output}: trained anew on {len(corpus)} sentences from {len(images)} "
              f"saved frames, {len(model.classes)} classes")
    else:
        base = load_model(args.base)
        if base.state is None:
            raise SemanticError(f"{args.base}: has no training state to continue from (a "
                                "published matrix?); rebuild without --from")
        state = update(base.state, corpus, params)
        model = SemanticModel.from_state(
            args.output.stem, state, params,
            {"sha256": corpus.sha256(), "sentences": len(corpus), "base": base.corpus},
            [*base.provenance, {**entry, "updated": base.name}], base.place_type, base.rooms)
        print(f"{args.output}: {base.name} updated with {len(corpus)} sentences from "
              f"{len(images)} saved frames, {len(model.classes)} classes "
              f"({len(model.classes) - len(base.classes)} new)")
        if args.base_corpus is not None:
            union = Corpus.read_parquet(args.base_corpus).extended(corpus)
            full = _train_model(union, params, "full-retrain", args.place, [])
            print(f"update vs full retrain on the union ({len(union)} sentences): mean "
                  f"|difference| {matrix_distance(model, full):.4f} over shared pairs")
    model.save(args.output, overwrite=args.force, inputs=_inputs(args))
    return 0


def run_model_show(args: argparse.Namespace) -> int:
    from objnav.semantic.paper import load_model

    _check_output(args, args.png)
    model = load_model(args.model)
    classes = args.classes or list(model.classes)
    for name in classes:
        model.index(name)
    header = "| target \\ object | " + " | ".join(classes) + " |"
    lines = [f"{model.name}" + (f" ({model.place_type})" if model.place_type else "") +
             ": rows are targets, values are row-normalised relatedness", "", header,
             "|---" * (len(classes) + 1) + "|"]
    for target in classes:
        cells = ["—" if target == obj else f"{model.relatedness(target, obj):.3f}".rstrip("0")
                 .rstrip(".") for obj in classes]
        lines.append(f"| {target} | " + " | ".join(cells) + " |")
    if model.rooms:
        lines += ["", "rooms: the share of each place type's images showing the class", "",
                  "| class | " + " | ".join(model.rooms) + " |",
                  "|---" * (len(model.rooms) + 1) + "|"]
        for name in classes:
            shares = [f"{model.rooms[place].get(name, 0.0):.2f}" for place in model.rooms]
            lines.append(f"| {name} | " + " | ".join(shares) + " |")
    print("\n".join(lines))
    if args.png is not None:
        from objnav.outputs import atomic_output

        with atomic_output(args.png, overwrite=args.force, inputs=_inputs(args)) as stream:
            _heatmap(model, classes, stream)
        print(f"\nheatmap: {args.png}")
    return 0


def _heatmap(model: SemanticModel, classes: list[str], path: IO[bytes]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    values = np.array([[np.nan if t == o else model.relatedness(t, o) for o in classes]
                       for t in classes])
    size = 0.45 * len(classes) + 2
    figure, axes = plt.subplots(figsize=(size + 1, size), dpi=120)
    image = axes.imshow(values, cmap="viridis", vmin=0, vmax=1)
    axes.set_xticks(range(len(classes)), classes, rotation=45, ha="right", fontsize=7)
    axes.set_yticks(range(len(classes)), classes, fontsize=7)
    if len(classes) <= 14:
        for i in range(len(classes)):
            for j in range(len(classes)):
                if i != j:
                    axes.text(j, i, f"{values[i, j]:.2f}", ha="center", va="center", fontsize=6,
                              color="white" if values[i, j] < 0.6 else "black")
    axes.set_xlabel("object", fontsize=8)
    axes.set_ylabel("target", fontsize=8)
    axes.set_title(model.name, fontsize=9)
    figure.colorbar(image, ax=axes, fraction=0.046)
    figure.tight_layout()
    figure.savefig(path, format="png")
    plt.close(figure)


def run_model_eval(args: argparse.Namespace) -> int:
    from objnav.semantic.errors import SemanticError
    from objnav.semantic.paper import load_model
    from objnav.semantic.reliability import plot_reliability, reliability

    _check_output(args, args.png)
    model = load_model(args.model)
    images, _ = _images(args)
    if images is None:  # model eval offers no --corpus: its sources are all images
        raise SemanticError("model eval reads images, not a corpus")
    report = reliability(model, images, args.targets)
    if args.json:
        fmt.print_json(report.to_json())
    else:
        print(f"reliability of {model.name} on {len(images)} images\n")
        print(report.table())
    if args.png is not None:
        from objnav.outputs import atomic_output

        with atomic_output(args.png, overwrite=args.force, inputs=_inputs(args)) as stream:
            plot_reliability(report, stream)
    return 0


def run_model_compare(args: argparse.Namespace) -> int:
    from objnav.semantic.paper import load_model
    from objnav.semantic.reliability import compare

    a, b = load_model(args.a), load_model(args.b)
    rows = compare(a, b)
    print(f"{a.name} vs {b.name}: {len(rows)} shared targets\n")
    print("| target | Spearman rho | top-3 agreement |\n|---|---|---|")
    for row in rows:
        rho = "—" if math.isnan(row.spearman) else f"{row.spearman:.3f}"
        print(f"| {row.target} | {rho} | {row.top3_agreement:.2f} |")
    valid = [r.spearman for r in rows if not math.isnan(r.spearman)]
    mean_rho = sum(valid) / len(valid) if valid else math.nan
    print(f"\nmean rho {mean_rho:.3f}, mean top-3 agreement "
          f"{sum(r.top3_agreement for r in rows) / len(rows):.2f}, mean |difference| "
          f"{matrix_distance(a, b):.3f}")
    return 0


def run_model_default(args: argparse.Namespace) -> int:
    from objnav.semantic.corpus import Corpus

    _check_output(args, args.output)  # before minutes of rendering and training
    seeds = range(args.first_scene, args.first_scene + args.scenes)
    images = _sim_views(seeds, args.views, args.seed)
    corpus = Corpus.from_images(images).filtered(min_count=args.min_count)
    params = _params(args, corpus)
    command = (f"objnav model default --scenes {args.scenes} --first-scene {args.first_scene} "
               f"--views {args.views} --min-count {args.min_count} --seed {args.seed}")
    model = _train_model(corpus, params, "default", None, [{
        "built_from": f"sim views of generated scenes {seeds.start}..{seeds.stop - 1}",
        "command": command, "views": len(images), "sentences": len(corpus)}])
    model.save(args.output, overwrite=args.force)
    print(f"{args.output}: {len(model.classes)} classes from {len(corpus)} sentences of "
          f"{len(images)} views in {args.scenes} generated scenes")
    return 0
