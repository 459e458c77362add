"""One help formatter for every parser: each option's help ends with its default, written
once, by the formatter (help texts do not spell defaults out themselves)."""

from __future__ import annotations

import argparse
import enum
from pathlib import Path

DEFAULT_WORD = "(default"


def default_text(action: argparse.Action) -> str | None:
    """The default an option's help names, or None where there is none worth naming (no
    default, a flag that is off, an empty list or text, a positional)."""
    default: object = action.default
    if (not action.option_strings or default is None or default is argparse.SUPPRESS
            or isinstance(default, bool) or default in ("", [], ())):
        return None
    if isinstance(default, enum.Enum):
        return str(default.value)
    if isinstance(default, float):
        return f"{default:g}"
    if isinstance(default, Path):
        return str(default)
    return str(default)


def names_default(help_text: str) -> bool:
    """Whether a help text already says its default (in words the formatter cannot write, such
    as "default: as --association")."""
    return DEFAULT_WORD in help_text


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """Appends " (default: X)" to every option with a default, help text or not."""

    def _format_action(self, action: argparse.Action) -> str:
        if not action.help and default_text(action) is not None:
            action = _with_help(action, self._default_suffix(action).strip())
        return super()._format_action(action)

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if names_default(text) or default_text(action) is None:
            return text
        return text + self._default_suffix(action)

    @staticmethod
    def _default_suffix(action: argparse.Action) -> str:
        # Escaped: argparse %-formats the help text.
        return f" (default: {default_text(action)})".replace("%", "%%")


class RawDescriptionDefaultsHelpFormatter(DefaultsHelpFormatter,
                                          argparse.RawDescriptionHelpFormatter):
    """The same, keeping the description's line breaks."""


def _with_help(action: argparse.Action, help_text: str) -> argparse.Action:
    import copy

    shown = copy.copy(action)
    shown.help = help_text
    return shown
