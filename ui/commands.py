"""Subcommands of `workcell` that need the learning side (registered through the
`workcell.commands` entry point, so that workcell/ never imports learning/ or ui/)."""

from __future__ import annotations

import argparse


def add_commands(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the learning-side subcommands."""
    from ui.features_command import add_features_command
    from ui.learn_command import add_learn_commands
    from ui.match_command import add_match_command
    from ui.recognize_command import add_recognize_command
    from ui.serve_command import add_serve_command

    add_features_command(subparsers)
    add_match_command(subparsers)
    add_learn_commands(subparsers)
    add_recognize_command(subparsers)
    add_serve_command(subparsers)
