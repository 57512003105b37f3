"""One rule for every rate option: finite, 0 < x <= 1000 Hz, else a usage error (exit 2) that
names the option and the value; the same rule in the library and in report.toml."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import click
import pytest

from gesturedata.cli import _COMMANDS, main
from gesturedata.cli._common import RATE_HZ, RateHz
from gesturedata.errors import DatasetError

BAD = ("5000", "nan", "inf", "-inf", "0", "-1", "1e9", "30Hz")

# every verb's rate options
RATE_OPTIONS = {
    ("convert", "--rate"),
    ("convert", "--fps"),
    ("retarget", "--rate"),
    ("retarget", "--fps"),
    ("audit", "--fps"),
    ("speak", "--rate"),
    ("recognize fit", "--rate"),
    ("recognize evaluate", "--rate"),
    ("recognize segment", "--fps"),
    ("stimuli", "--fps"),
}


def _options() -> dict[tuple[str, str], click.Option]:
    out: dict[tuple[str, str], click.Option] = {}
    for verb, (module, _) in _COMMANDS.items():
        cmd = importlib.import_module(f"gesturedata.cli.{module}").command
        subs = cmd.commands.items() if isinstance(cmd, click.Group) else [("", cmd)]
        for sub, c in subs:
            for p in c.params:
                if isinstance(p, click.Option):
                    out[(f"{verb} {sub}".strip(), p.opts[0])] = p
    return out


def test_every_rate_option_has_the_one_rate_type() -> None:
    opts = _options()
    rate_like = {
        key
        for key, p in opts.items()
        if p.name in ("fps", "rate", "rate_hz") or isinstance(p.type, RateHz)
    }
    assert rate_like == RATE_OPTIONS
    for key in RATE_OPTIONS:
        assert opts[key].type is RATE_HZ, key


def _args(verb: str, demo: Path, out: Path) -> list[str]:
    openpose = str(demo / "speaker_c_openpose")
    return {
        "convert": ["convert", openpose, "-o", str(out)],
        "retarget": ["retarget", openpose, "-o", str(out)],
        "audit": ["audit", openpose, "-o", str(out)],
        "speak": ["speak", "hello there", "-o", str(out)],
        "recognize fit": ["recognize", "fit", openpose, "-o", str(out)],
        "recognize evaluate": ["recognize", "evaluate", "--demo"],
        "recognize segment": ["recognize", "segment", openpose],
        "stimuli": ["stimuli", "--system", f"a={openpose}", "-o", str(out)],
    }[verb]


def _run(capsys: pytest.CaptureFixture[str], args: list[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(args)
        raise SystemExit(0)
    out, err = capsys.readouterr()
    code = exc.value.code
    return (0 if code is None else int(code)), out, err


@pytest.mark.parametrize(("verb", "option"), sorted(RATE_OPTIONS))
def test_a_nonsense_rate_is_a_usage_error_naming_option_and_value(
    verb: str,
    option: str,
    demo_recordings: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "out"
    for bad in BAD:
        code, stdout, err = _run(capsys, [*_args(verb, demo_recordings, out), option, bad])
        assert code == 2, (verb, option, bad, err)
        assert f"'{option}'" in err and bad in err and stdout == "", (verb, option, bad, err)
        assert "holds no timestamps" not in err
        assert not out.exists()
    code, stdout, _ = _run(capsys, [*_args(verb, demo_recordings, out), option, "nan", "--json"])
    doc = json.loads(stdout)
    assert code == 2 and doc["kind"] == "BadParameter" and option in doc["error"]


def test_the_bounds_themselves() -> None:
    assert RATE_HZ.convert("1000", None, None) == 1000.0
    assert RATE_HZ.convert(" 1e-3 ", None, None) == 0.001
    assert RATE_HZ.convert(15.0, None, None) == 15.0
    for bad in ("1000.0001", "0.0", "nan", "inf"):
        with pytest.raises(click.BadParameter):
            RATE_HZ.convert(bad, None, None)


def test_the_library_convert_refuses_the_same_rates(demo_recordings: Path, tmp_path: Path) -> None:
    from gesturedata.dataset import ConvertOptions, convert

    src = demo_recordings / "speaker_c_openpose"
    cases = [({"fps": 5000.0}, "fps"), ({"fps": float("nan")}, "fps"),
             ({"rate_hz": float("inf")}, "rate_hz"), ({"rate_hz": 0.0}, "rate_hz")]  # fmt: skip
    for kwargs, field in cases:
        with pytest.raises(DatasetError) as info:
            convert([src], tmp_path / "ds", ConvertOptions(**kwargs))  # type: ignore[arg-type]
        assert info.value.field == field and "0 < x <= 1000" in str(info.value)
        assert not (tmp_path / "ds").exists()
