"""The argument parser of adhesio's commands: a usage error is one line and exit code 2.

:class:`Parser` is an :class:`argparse.ArgumentParser` whose ``error`` raises
:class:`UsageError` (message ``"<prog>: error: <message>"``, with ``see_help`` followed by
``" (see <prog> --help)"``) instead of printing the usage block and exiting; the command's
``main`` prints the message on stderr and returns :data:`EXIT_USAGE`.  Subcommands made with
``add_subparsers`` are parsers of the same kind with the same ``see_help``.
"""
from __future__ import annotations

import argparse
import functools

#: exit code of a usage error (as argparse's own)
EXIT_USAGE = 2


class UsageError(Exception):
    """A command-line mistake: one line on stderr, exit code 2."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises :class:`UsageError` (one line) on a usage error."""

    def __init__(self, *args, see_help: bool = False, **kwargs):
        self.see_help = see_help
        super().__init__(*args, **kwargs)

    def add_subparsers(self, **kwargs):
        kwargs.setdefault("parser_class", functools.partial(type(self), see_help=self.see_help))
        return super().add_subparsers(**kwargs)

    def error(self, message):
        hint = f" (see {self.prog} --help)" if self.see_help else ""
        raise UsageError(f"{self.prog}: error: {message}{hint}")


__all__ = ["Parser", "UsageError", "EXIT_USAGE"]
