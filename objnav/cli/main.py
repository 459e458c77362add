"""Entry point: parse, dispatch to a command, map known errors to one line."""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, NoReturn, cast

from objnav import __version__
from objnav.cli import (
    bags,
    bench,
    demo,
    detect,
    diff,
    evaluate,
    extras,
    info,
    log,
    mapping,
    record,
    replay,
    semantic,
    serve,
    sim,
)
from objnav.cli.helpformat import DefaultsHelpFormatter

if TYPE_CHECKING:
    from objnav.cli.args import Commands
from objnav.errors import ObjnavError

PROG = "objnav"
EXIT_ERROR = 1
EXIT_USAGE = 2

# Every command group, in the order `objnav --help` lists them.
COMMANDS = (info.register, log.register, record.register, replay.register, replay.register_resim,
            diff.register, evaluate.register, mapping.register, detect.register, bags.register,
            sim.register_scene,
            semantic.register_corpus, semantic.register_model, bench.register, serve.register,
            demo.register)


class OneLineParser(argparse.ArgumentParser):
    """Usage errors as one line (with a pointer to --help) instead of the usage block; help
    through the one formatter that names every option's default."""

    def _get_formatter(self) -> argparse.HelpFormatter:
        # A parser given its own formatter (RawDescription…) keeps it; every other one names
        # every option's default.
        if self.formatter_class is argparse.HelpFormatter:
            return DefaultsHelpFormatter(prog=self.prog)
        return super()._get_formatter()

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog=PROG,
        description="Semantic object navigation built around logs: record runs, inspect, "
                    "check and repair logs.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="show debug messages")
    # Every subcommand's parser is a OneLineParser; the table is typed as argparse's.
    commands = cast("Commands", parser.add_subparsers(dest="command", metavar="COMMAND",
                                                      parser_class=OneLineParser))
    commands.required = True
    for register in COMMANDS:
        register(commands)
    return parser


class _OneLineWarnings(logging.Handler):
    def emit(self, record: logging.LogRecord) -> None:
        print(f"{PROG}: {record.levelname.lower()}: {record.getMessage()}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    handler = _OneLineWarnings()
    root = logging.getLogger()
    root.addHandler(handler)
    root.setLevel(logging.DEBUG if args.verbose else logging.WARNING)
    try:
        code: int = args.run(args)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return code
    except BrokenPipeError:
        # `objnav info LOG | head`: the reader has all it wanted; that is no failure.
        _silence_stdout()
        return 0
    except ObjnavError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return EXIT_ERROR
    except ModuleNotFoundError as err:
        missing = extras.missing_extra(err)
        if missing is None:
            raise
        command = extras.command_name(parser, sys.argv[1:] if argv is None else argv)
        print(f"{PROG}: error: {extras.install_hint(command, *missing)}", file=sys.stderr)
        return EXIT_ERROR
    except FileNotFoundError as err:
        print(f"{PROG}: error: {err.filename}: no such file or directory", file=sys.stderr)
        return EXIT_ERROR
    except OSError as err:
        where = f"{err.filename}: " if err.filename else ""
        print(f"{PROG}: error: {where}{err.strerror or err}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    finally:
        root.removeHandler(handler)


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's last flush does not fail again."""
    try:
        descriptor = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # replaced by a test or an embedding program
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, descriptor)
    os.close(devnull)


def entry() -> NoReturn:
    sys.exit(main())


if __name__ == "__main__":
    entry()
