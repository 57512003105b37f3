"""Report configuration: defaults load, and every problem is reported at once."""

from __future__ import annotations

from pathlib import Path

import pytest

from gesturedata.errors import ConfigError
from gesturedata.report.config import load_config

ROOT = Path(__file__).resolve().parents[2]


def _write(tmp_path: Path, text: str) -> Path:
    (tmp_path / "reports").mkdir(exist_ok=True)
    path = tmp_path / "reports" / "report.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_default_config_names_the_demo_files() -> None:
    text = (ROOT / "reports" / "report.toml").read_text(encoding="utf-8")
    assert "recordings/speaker_a.mcap" in text
    assert 'animations = "builtin"' in text


def test_all_problems_listed_at_once(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        """
[data]
recordings = ["recordings/nothing_here.mcap"]
robot = "asimo"
rate_hz = -3
[generators]
names = ["gmm", "no_such_generator"]
[fgd]
covariance_type = "banana"
[questionnaire]
files = ["missing.csv"]
systems = ["gmm"]
correction = "sidak"
[extra]
x = 1
""",
    )
    with pytest.raises(ConfigError) as info:
        load_config(path)
    msg = str(info.value)
    for needle in (
        "nothing_here.mcap",
        "asimo",
        "rate_hz",
        "no_such_generator",
        "banana",
        "missing.csv",
        "exactly two systems",
        "sidak",
        "[extra]",
    ):
        assert needle in msg, needle
    assert "9 problem(s)" in msg


def test_valid_config_resolves_paths(tmp_path: Path) -> None:
    rec = tmp_path / "recordings"
    rec.mkdir()
    (rec / "a.mcap").write_bytes(b"x")
    (rec / "b.mcap").write_bytes(b"x")
    path = _write(
        tmp_path,
        """
[data]
recordings = ["recordings/*.mcap"]
fps = 25
[generators]
names = ["gmm"]
seconds = 12.5
[generators.params.gmm]
n_components = 4
""",
    )
    cfg = load_config(path)
    assert cfg.recordings == (rec / "a.mcap", rec / "b.mcap")
    assert cfg.fps == 25.0
    assert cfg.generators == ("gmm",)
    assert cfg.generator_params == {"gmm": {"n_components": 4}}
    assert cfg.seconds == 12.5
    assert cfg.reference == "builtin"
    assert cfg.to_dict()["recordings"] == [str(rec / "a.mcap"), str(rec / "b.mcap")]


def test_not_toml(tmp_path: Path) -> None:
    path = _write(tmp_path, "[data\nrecordings = 3")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(path)


def test_missing_config_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.toml")


def test_simulated_ratings_are_declared_not_guessed_from_the_file_name() -> None:
    from dataclasses import replace

    from gesturedata.report.config import ReportConfig
    from gesturedata.report.run import _questionnaire_note

    base = ReportConfig(
        source=None, recordings=(), fps=None, robot="pepper", rate_hz=15.0, unit_length=4,
        stride=4, robot_recording=None, reference="builtin", generators=(),
        questionnaire_files=(Path("questionnaire_example.csv"),),
    )  # fmt: skip
    assert _questionnaire_note(base) == ""
    assert "SIMULATED" in _questionnaire_note(replace(base, questionnaire_simulated=True))


@pytest.mark.parametrize(
    ("line", "needle"),
    [
        ("fps = 5000.0", "data.fps: 5000.0 is outside 0 < x <= 1000"),
        ("fps = nan", "data.fps: nan is not a finite number"),
        ("fps = inf", "data.fps: inf is not a finite number"),
        ("rate_hz = 0", "data.rate_hz: 0 is outside 0 < x <= 1000"),
        ('fps = "30"', "data.fps: '30' is not a number"),
    ],
)
def test_rates_are_checked_as_every_rate_option_is(tmp_path: Path, line: str, needle: str) -> None:
    rec = tmp_path / "recordings"
    rec.mkdir()
    (rec / "a.mcap").write_bytes(b"x")
    path = _write(tmp_path, f'[data]\nrecordings = ["recordings/a.mcap"]\n{line}\n')
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert needle in str(info.value)


def test_split_none_is_for_evaluate_not_the_report(tmp_path: Path) -> None:
    rec = tmp_path / "recordings"
    rec.mkdir()
    (rec / "a.mcap").write_bytes(b"x")
    path = _write(
        tmp_path, '[data]\nrecordings = ["recordings/a.mcap"]\n[split]\nmethod = "none"\n'
    )
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert "evaluate --split none" in str(info.value) and "needs a split" in str(info.value)


def test_typed_sections_give_the_protocol_and_the_split(tmp_path: Path) -> None:
    # [fgd] and [split] become an FgdConfig and a SplitSpec: the Protocol and the split come from
    # them (nothing downstream applies defaults of its own), and config.fgd / config.split in
    # metrics.json keep their keys and values
    (tmp_path / "rec.mcap").write_bytes(b"")
    path = _write(
        tmp_path,
        """
[data]
recordings = ["rec.mcap"]
[fgd]
spaces = ["kinematic", "posvel"]
repeats = 2
bootstrap = 50
window = 9
seed = 7
[split]
method = "by-speaker"
test_speakers = ["b"]
seed = 3
""",
    )
    config = load_config(path)
    p = config.fgd.protocol(config.transition)
    assert (p.spaces, p.default_space, p.fits, p.n_boot, p.seed) == (
        ("kinematic", "posvel"), "kinematic", 2, 50, 7,
    )  # fmt: skip
    assert p.space_params == {
        "gmm_posterior": {"n_components": 16, "covariance_type": "full"},
        "posvel": {"window": 9},
        "autoencoder": {"window": 9},
    }
    assert (config.split.method, config.split.test_speakers, config.split.seed) == (
        "by-speaker", ("b",), 3,
    )  # fmt: skip
    doc = config.to_dict()
    assert doc["fgd"] == {
        "n_components": 16, "covariance_type": "full", "repeats": 2, "seed": 7,
        "spaces": ["kinematic", "posvel"], "default_space": "kinematic", "bootstrap": 50,
        "window": 9,
    }  # fmt: skip
    assert doc["split"] == {"method": "by-speaker", "fraction": 0.3, "test_speakers": ["b"],
                            "seed": 3}  # fmt: skip


def test_a_seed_that_is_not_an_integer_is_a_problem(tmp_path: Path) -> None:
    (tmp_path / "rec.mcap").write_bytes(b"")
    path = _write(
        tmp_path, '[data]\nrecordings = ["rec.mcap"]\n[fgd]\nseed = "x"\n[split]\nseed = 1.5\n'
    )
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert "fgd.seed must be an integer, got 'x'" in str(err.value)
    assert "split.seed must be an integer, got 1.5" in str(err.value)


def test_generator_params_that_are_not_a_table_are_a_problem(tmp_path: Path) -> None:
    (tmp_path / "rec.mcap").write_bytes(b"")
    path = _write(
        tmp_path,
        '[data]\nrecordings = ["rec.mcap"]\n[generators]\nnames = ["gmm"]\n'
        '[generators.params]\ngmm = [["n_components", 4]]\n',
    )
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert "generators.params.gmm must be a table, got [['n_components', 4]]" in str(err.value)
    assert "1 problem(s)" in str(err.value)
