"""The command line's parser pieces, shared by the ``gaitevo.cli`` commands."""

from __future__ import annotations

import argparse


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Defaults shown once (where the help does not already say it, and there is
    one: not for a flag, nor where the default is None), examples as written."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" in text or action.default in (None, False, argparse.SUPPRESS):
            return text
        if action.option_strings or action.nargs in ("?", "*"):
            return text + " (default: %(default)s)"
        return text


class Parser(argparse.ArgumentParser):
    """Bad arguments: one line and exit status 2, like every other bad input."""

    def error(self, message):
        self.exit(2, f"gaitevo: error: {self.prog}: {message} (see {self.prog} --help)\n")


def sub_parser(sub, name: str, help: str, examples: str = "", **kw):
    """A subcommand with a one-line purpose, shown defaults and examples."""
    return sub.add_parser(name, help=help, description=help, formatter_class=Formatter,
                          epilog=("examples:\n" + examples) if examples else None, **kw)
