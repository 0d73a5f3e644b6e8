"""The command line's parser pieces, shared by ``gaitevo.cli`` and ``gaitevo.runner.cli``."""

from __future__ import annotations

import argparse


class Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults shown, examples kept as written."""


class Parser(argparse.ArgumentParser):
    """Bad arguments: one line and exit status 2, like every other bad input."""

    def error(self, message):
        self.exit(2, f"gaitevo: error: {self.prog}: {message} (see {self.prog} --help)\n")


def sub_parser(sub, name: str, help: str, examples: str = "", **kw):
    """A subcommand with a one-line purpose, shown defaults and examples."""
    return sub.add_parser(name, help=help, description=help, formatter_class=Formatter,
                          epilog=("examples:\n" + examples) if examples else None, **kw)
