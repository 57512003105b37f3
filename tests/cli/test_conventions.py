"""One convention over every verb: --force, range-checked numbers, KNOWN_ROBOTS, one --method
default, and --json errors as one document on stdout with the usual exit codes."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import click
import pytest

from gesturedata.cli import _COMMANDS, main
from gesturedata.cli._common import DEFAULT_METHOD
from gesturedata.robots import KNOWN_ROBOTS

ROOT = Path(__file__).resolve().parents[2]


def _commands() -> dict[str, click.Command]:
    out: dict[str, click.Command] = {}
    for verb, (module, _) in _COMMANDS.items():
        cmd = importlib.import_module(f"gesturedata.cli.{module}").command
        if isinstance(cmd, click.Group):
            for sub, subcmd in cmd.commands.items():
                out[f"{verb} {sub}"] = subcmd
        else:
            out[verb] = cmd
    return out


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
        raise SystemExit(0)
    out, err = capsys.readouterr()
    code = exc.value.code
    return (0 if code is None else int(code)), out, err


# every verb that writes, with arguments that pass click's own checks; the output is PATH/out
def _writers(tmp: Path) -> dict[str, tuple[list[str], Path]]:
    src = tmp / "input.mcap"
    src.write_bytes(b"not read: the output check comes first")
    model = tmp / "model"
    model.mkdir()
    f, d = tmp / "out.file", tmp / "out_dir"
    return {
        "retarget": (["retarget", str(src), "-o", str(f)], f),
        "audit": (["audit", str(src), "-o", str(f)], f),
        "evaluate": (
            [
                "evaluate",
                "--reference",
                "builtin",
                "--real",
                str(model),
                "--system",
                f"a={model}",
                "-o",
                str(f),
            ],
            f,
        ),
        "demo": (["demo", "-o", str(d)], d / "speaker_a.mcap"),
        "export": (["export", str(model), "--to", "npz", "-o", str(f)], f),
        "train": (["train", str(model), "-g", "gmm", "-o", str(d)], d),
        "generate": (["generate", str(model), "-s", "1", "-o", str(d)], d),
        "keypose": (["keypose", str(src), "-o", str(f)], f),
        "speak": (["speak", "hello", "-o", str(f)], f),
        "recognize fit": (["recognize", "fit", "a=b", "-o", str(d)], d),
    }


@pytest.mark.parametrize(
    "verb",
    ["retarget", "audit", "evaluate", "demo", "export", "train", "generate", "keypose", "speak"],
)
def test_every_writer_refuses_an_existing_output_without_force(
    verb: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args, out = _writers(tmp_path)[verb]
    out.parent.mkdir(parents=True, exist_ok=True)
    if verb in ("train", "generate"):
        out.mkdir()
    else:
        out.write_text("earlier result")
    code, stdout, stderr = _run(capsys, *args)
    assert code == 1, stderr
    assert "already exists; pass --force" in stderr and str(out) in stderr
    assert stdout == ""
    if out.is_file():
        assert out.read_text() == "earlier result"
    code, stdout, _ = _run(capsys, *args, "--json")
    doc = json.loads(stdout)
    assert code == 1
    assert doc["kind"] == "OutputExistsError" and doc["path"] == str(out)
    assert "--force" in doc["error"]


def test_every_writer_has_force() -> None:
    cmds = _commands()
    writing = ["retarget", "audit", "evaluate", "demo", "export", "train", "generate"]
    writing += ["keypose", "speak", "convert", "recognize fit"]
    for verb in writing:
        assert "force" in {p.name for p in cmds[verb].params}, verb


def test_rates_and_counts_are_range_checked_and_robots_are_known() -> None:
    unchecked = []
    for verb, cmd in _commands().items():
        for p in cmd.params:
            if not isinstance(p, click.Option):
                continue
            if p.type in (click.FLOAT, click.INT):
                unchecked.append(f"{verb} {p.opts[0]}")
            if p.name == "robot":
                assert isinstance(p.type, click.Choice), verb
                assert tuple(p.type.choices) == KNOWN_ROBOTS, verb
            if p.name == "method":
                assert isinstance(p.type, click.Choice), verb
                # one default: closed-form, or none shown (recognize: its pipeline's own)
                assert p.default == DEFAULT_METHOD or not isinstance(p.default, str), verb
    assert unchecked == []
    sources = "".join(f.read_text() for f in (ROOT / "gesturedata" / "cli").glob("*.py"))
    assert '["pepper", "nao"]' not in sources and "('pepper', 'nao')" not in sources


def test_a_rate_out_of_range_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "x.mcap"
    src.write_bytes(b"")
    for bad in ("0", "-3", "nan", "1e9"):
        code, out, err = _run(
            capsys, "retarget", str(src), "-o", str(tmp_path / "o"), "--rate", bad
        )
        assert code == 2 and "--rate" in err and out == "", bad
    code, out, err = _run(
        capsys, "speak", "hi", "-o", str(tmp_path / "o"), "--expressivity", "2", "--json"
    )
    doc = json.loads(out)
    assert code == 2 and doc["kind"] == "BadParameter" and "--expressivity" in doc["error"]


def test_json_errors_are_one_document_with_the_usual_exit_codes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "notes.txt"
    bad.write_text("not a recording")
    code, out, err = _run(capsys, "inspect", str(bad), "--json")
    doc = json.loads(out)
    assert code == 1 and set(doc) >= {"error", "kind", "path"}
    assert doc["kind"] == "IngestError" and doc["path"] == str(bad)
    assert "error:" in err  # the human line stays on stderr
    code, out, _ = _run(capsys, "convert", "--json")  # no PATHS: wrong usage
    doc = json.loads(out)
    assert code == 2 and doc["kind"] == "MissingParameter" and doc["path"] is None
    code, out, err = _run(capsys, "inspect", str(bad))  # without --json: nothing on stdout
    assert code == 1 and out == "" and "error:" in err


def test_progress_bars_start_no_thread(tmp_path: Path) -> None:
    """An enabled bar draws and starts no monitor thread (tqdm's default starts one, which
    would keep a long MCAP channel from being read in two processes)."""
    import threading

    from gesturedata.cli._common import progress_bar

    before = {t.ident for t in threading.enumerate()}
    with (tmp_path / "bar.txt").open("w") as out:
        bar = progress_bar(total=3, desc="convert", file=out, disable=False, mininterval=0)
        for _ in range(3):
            bar.update(1)
        bar.close()
    assert "convert" in (tmp_path / "bar.txt").read_text()
    assert {t.ident for t in threading.enumerate()} <= before
