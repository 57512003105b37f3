"""The ``gesturedata`` command line.

Each verb lives in its own module ``gesturedata.cli._<verb>`` exposing a click command named
``command``; this group loads a verb's module only when it runs (fast ``--help``, and one stage's
heavy imports never slow another). Conventions (DESIGN.md): ``--json`` prints one JSON document on
stdout and nothing else there; exit codes are 0 success, 1 a :class:`GestureDataError` (bad input,
printed without a traceback), 2 wrong usage.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

import click

from gesturedata.errors import GestureDataError

__all__ = ["main"]

# verb -> (module, one-line help shown by `gesturedata --help`)
_COMMANDS: dict[str, tuple[str, str]] = {
    "inspect": (
        "_inspect",
        "Topics, types, counts and rates of a recording, and what is readable.",
    ),
    "demo": ("_demo", "Write the deterministic demo recordings."),
    "retarget": ("_retarget", "Turn a recording into a robot joint trajectory (parquet)."),
    "convert": ("_convert", "Recordings -> unit-of-movement dataset folder."),
    "export": ("_export", "Export a dataset to npz, csv or the LeRobot layout."),
    "audit": ("_audit", "Write a rerun .rrd recording of a recording or dataset."),
    "generators": ("_generators", "List installed gesture generators."),
    "train": ("_train", "Train a generator on a dataset."),
    "generate": ("_generate", "Generate motion from a trained model into a dataset."),
    "evaluate": ("_evaluate", "Jerk, path length and FGD of systems against real data."),
    "stats": ("_stats", "Wilcoxon signed-rank tests with correction on questionnaire CSVs."),
    "report": ("_report", "Run the whole pipeline and write the report."),
    "keypose": ("_keypose", "Key-posture imitation of a trajectory or dataset (seed 001)."),
    "speak": ("_speak", "Text-driven rule-based gestures with TCB splines (seed 002)."),
    "recognize": ("_recognize", "Gesture segmentation and recognition with attractor networks."),
}


class _LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(_COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in _COMMANDS:
            return None
        module_name, help_text = _COMMANDS[cmd_name]
        module = importlib.import_module(f"gesturedata.cli.{module_name}")
        cmd: click.Command = module.command
        if cmd.short_help is None:
            cmd.short_help = help_text
        return cmd

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # list verbs from the table, without importing every stage
        with formatter.section("Commands"):
            formatter.write_dl([(name, text) for name, (_, text) in _COMMANDS.items()])


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="gesturedata")
def _group() -> None:
    """gesturedata: robot gesture datasets and evaluation, from ROS recordings to reports."""


def _format_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    line: str | None = None,
) -> str:
    """One line per warning for a user (no source line); the class name for our own warnings."""
    from gesturedata.errors import GestureDataWarning

    if issubclass(category, GestureDataWarning):
        return f"warning: {message}\n"
    return f"warning ({category.__name__}): {message}\n"


def main(argv: list[str] | None = None) -> Any:
    """Run the CLI; a :class:`GestureDataError` prints as ``error: ...`` and exits with code 1."""
    import warnings

    warnings.formatwarning = _format_warning
    try:
        return _group.main(args=argv, prog_name="gesturedata", standalone_mode=False)
    except GestureDataError as err:
        click.echo(f"error: {err}", err=True)
        sys.exit(1)
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        sys.exit(130)
    except click.ClickException as err:
        err.show()
        sys.exit(err.exit_code)
    except click.exceptions.Exit as err:
        sys.exit(err.exit_code)
