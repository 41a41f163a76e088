"""How the command line prints its help: filled paragraphs, the defaults, plain text only."""

from __future__ import annotations

import argparse
import textwrap

__all__ = ["Formatter", "fill"]


def fill(text: str, width: int = 79) -> str:
    """Wrap each paragraph of ``text``; indented lines (command examples) stay as they are."""
    out = []
    for paragraph in text.split("\n\n"):
        if paragraph.startswith(" ") or "\n " in paragraph:
            out.append(paragraph)
        else:
            out.append(textwrap.fill(" ".join(paragraph.split()), width))
    return "\n\n".join(out)


class Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults in every option's help (none shown when there is no default); raw epilogs."""

    def _get_help_string(self, action):
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)
