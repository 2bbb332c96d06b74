"""The --help layout of commands that end with examples: the description wrapped as usual,
the epilog (the examples, written with their own line breaks) kept line for line."""

from __future__ import annotations

import argparse

__all__ = ["ExampleHelpFormatter"]


class ExampleHelpFormatter(argparse.HelpFormatter):
    """A text with line breaks of its own (the epilog's examples) is printed as written;
    one without (a description) is wrapped to the terminal as by the default formatter."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)
