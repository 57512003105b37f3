"""The ``gesturedata`` command line.

Each verb lives in its own module ``gesturedata.cli._<verb>`` exposing a click command named
``command``; this group loads a verb's module only when it runs (fast ``--help``, and one stage's
heavy imports never slow another). Conventions (docs/cli.md): ``--json`` prints one JSON document on
stdout and nothing else there, an error included (``{"error", "kind", "path"}``); exit codes are 0
success, 1 a :class:`GestureDataError` (bad input, printed without a traceback), 2 wrong usage;
a verb that writes refuses an existing output unless ``--force``; rates and counts are
range-checked; robots are :data:`gesturedata.robots.KNOWN_ROBOTS`.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any, NotRequired, TypedDict

import click

from gesturedata.errors import GestureDataError, GestureDataWarning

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
    "export": ("_export", "Export to npz, csv, LeRobot, or a robot: qianim, ROS 2/1, NAOqi."),
    "audit": ("_audit", "Write a rerun .rrd recording of a recording or dataset."),
    "generators": ("_generators", "List installed gesture generators."),
    "train": ("_train", "Train a generator on a dataset."),
    "generate": ("_generate", "Generate motion from a trained model into a dataset."),
    "evaluate": ("_evaluate", "Jerk, path length and FGD of systems against real data."),
    "stats": ("_stats", "Wilcoxon signed-rank tests with correction on questionnaire CSVs."),
    "report": ("_report", "Run the whole pipeline and write the report."),
    "keypose": (
        "_keypose",
        "Key-posture imitation of a trajectory or dataset (De Silva et al.).",
    ),
    "speak": (
        "_speak",
        "Text-driven rule-based gestures with TCB splines (Ng-Thow-Hing et al.).",
    ),
    "recognize": ("_recognize", "Gesture segmentation and recognition with attractor networks."),
    "stimuli": ("_stimuli", "Robot videos, a counterbalanced plan and rating pages for a study."),
    "study": ("_study", "Study steps after the pages: collect ratings for `stats`."),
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
    if issubclass(category, GestureDataWarning):
        return f"warning: {message}\n"
    return f"warning ({category.__name__}): {message}\n"


def _wants_json(args: list[str]) -> bool:
    """Whether ``--json`` is among the options (before a ``--`` that ends them)."""
    head = args[: args.index("--")] if "--" in args else args
    return "--json" in head


class _ErrorDocument(TypedDict):
    """An error as ``--json`` prints it: the message, the error class, the file (or None) and,
    when the error names one, the field (:attr:`GestureDataError.field`)."""

    error: str
    kind: str
    path: str | None
    field: NotRequired[str]


def _error_document(err: BaseException, kind: str, path: str | None) -> None:
    from gesturedata.cli._common import emit_json

    field = getattr(err, "field", None)
    doc: _ErrorDocument = {"error": str(err), "kind": kind, "path": path}
    if field is not None:
        doc["field"] = field
    emit_json(doc)


def _error_document_click(err: click.ClickException, path: str | None) -> None:
    from gesturedata.cli._common import emit_json

    emit_json({"error": err.format_message(), "kind": type(err).__name__, "path": path})


def main(argv: list[str] | None = None) -> Any:
    """Run the CLI; a :class:`GestureDataError` prints as ``error: ...`` and exits with code 1.

    With ``--json`` an error is also one JSON document on stdout,
    ``{"error": message, "kind": class name, "path": file or null}``, with the same exit code
    (1 bad input, 2 wrong usage).
    """
    import warnings

    args = list(sys.argv[1:] if argv is None else argv)
    as_json = _wants_json(args)
    warnings.formatwarning = _format_warning
    try:
        return _run(args, as_json)
    finally:
        if argv is None:
            # the console command has done its work (the dataset is complete, the error said):
            # a Ctrl-C while the interpreter shuts down must not turn that into exit -2
            import contextlib
            import signal

            with contextlib.suppress(ValueError):  # not the main thread: nothing to guard
                signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run(args: list[str], as_json: bool) -> Any:
    """The command, with errors translated (see :func:`main`)."""
    try:
        return _group.main(args=args, prog_name="gesturedata", standalone_mode=False)
    except GestureDataError as err:
        click.echo(f"error: {err}", err=True)
        if as_json:
            _error_document(err, type(err).__name__, err.path)
        sys.exit(1)
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        sys.exit(130)
    except click.ClickException as err:
        err.show()
        if as_json:
            path = getattr(err, "filename", None)
            _error_document_click(err, None if path is None else str(path))
        sys.exit(err.exit_code)
    except click.exceptions.Exit as err:
        sys.exit(err.exit_code)
