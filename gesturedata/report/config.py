"""The report's configuration (``reports/report.toml``), loaded and validated in one pass.

Every problem (missing files, unknown generators or systems, bad values) is collected and reported
together in one :class:`~gesturedata.errors.ConfigError`, before any work starts.
"""

from __future__ import annotations

import datetime
import glob
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeAlias, TypedDict

from gesturedata.errors import ConfigError
from gesturedata.evaluation.evaluate import Protocol
from gesturedata.evaluation.spaces import DEFAULT_SPACE, DEFAULT_SPACES
from gesturedata.evaluation.split import SplitSpec

__all__ = [
    "ConfigRecord",
    "FgdConfig",
    "FgdRecord",
    "ReportConfig",
    "SplitRecord",
    "TomlTable",
    "TomlValue",
    "load_config",
]

TomlValue: TypeAlias = (
    str
    | int
    | float
    | bool
    | datetime.datetime
    | datetime.date
    | datetime.time
    | list["TomlValue"]
    | dict[str, "TomlValue"]
)
"""A value :mod:`tomllib` reads: a string, number, boolean, date/time, array or table."""
TomlTable: TypeAlias = dict[str, TomlValue]
"""A TOML table (a whole document, a ``[section]``, an inline table): key -> value."""

_KNOWN_SECTIONS = {"data", "reference", "generators", "fgd", "questionnaire", "split", "playback"}


class FgdRecord(TypedDict):
    """``config.fgd`` of ``metrics.json`` (:meth:`FgdConfig.to_dict`)."""

    n_components: int
    covariance_type: str
    repeats: int
    seed: int
    spaces: list[str]
    default_space: str
    bootstrap: int
    window: int


class SplitRecord(TypedDict):
    """``config.split`` of ``metrics.json``."""

    method: str
    fraction: float
    test_speakers: list[str]
    seed: int


class ConfigRecord(TypedDict):
    """``config`` of ``metrics.json`` (:meth:`ReportConfig.to_dict`: paths as strings)."""

    source: str | None
    recordings: list[str]
    fps: float | None
    robot: str
    rate_hz: float
    velocity: str
    unit_length: int
    stride: int
    robot_recording: str | None
    reference: str | list[str]
    generators: list[str]
    generator_params: dict[str, TomlTable]
    seconds: float
    seed: int
    fgd: FgdRecord
    questionnaire_files: list[str]
    questionnaire_systems: list[str]
    scale: str
    alpha: float
    correction: str
    questionnaire_simulated: bool
    split: SplitRecord
    transition: str


@dataclass(frozen=True)
class FgdConfig:
    """The feature spaces and how they are scored (``[fgd]`` of report.toml; ``evaluate``'s
    ``--space``, ``--repeats``, ``--bootstrap``, ``--n-components``, ``--covariance-type``).

    Attributes
    ----------
    n_components, covariance_type
        The GMM-posterior space's mixture.
    repeats
        Fit seeds per space (shared by every system).
    seed
        Seed of the fit seeds, draws, matched samples and degradations.
    spaces, default_space
        The spaces scored and the one of ``systems.NAME.fgd`` and the pairwise table.
    bootstrap
        Paired bootstrap draws asked for.
    window
        Frames per window of the windowed spaces (0: each space's default).
    """

    n_components: int = 16
    covariance_type: str = "full"
    repeats: int = 10
    seed: int = 0
    spaces: tuple[str, ...] = DEFAULT_SPACES
    default_space: str = DEFAULT_SPACE
    bootstrap: int = 200
    window: int = 0

    def protocol(self, transition: str, *, sanity: bool = True) -> Protocol:
        """The :class:`~gesturedata.evaluation.Protocol` that scores with these settings."""
        space_params: dict[str, dict[str, int | str]] = {
            "gmm_posterior": {
                "n_components": self.n_components,
                "covariance_type": self.covariance_type,
            }
        }
        if self.window:
            space_params.update(
                {"posvel": {"window": self.window}, "autoencoder": {"window": self.window}}
            )
        return Protocol(
            transition=transition, spaces=self.spaces, default_space=self.default_space,
            space_params=space_params, fits=self.repeats, n_boot=self.bootstrap, seed=self.seed,
            sanity=sanity,
        )  # fmt: skip

    def to_dict(self) -> FgdRecord:
        """JSON-ready view (the ``config.fgd`` of ``metrics.json``)."""
        return {
            "n_components": self.n_components,
            "covariance_type": self.covariance_type,
            "repeats": self.repeats,
            "seed": self.seed,
            "spaces": list(self.spaces),
            "default_space": self.default_space,
            "bootstrap": self.bootstrap,
            "window": self.window,
        }


@dataclass(frozen=True)
class ReportConfig:
    """A validated report configuration (paths resolved against the project root).

    Attributes
    ----------
    source
        The TOML file read (None for the built-in defaults).
    recordings
        Recording paths (globs expanded, sorted within each pattern).
    fps
        Frame rate of OpenPose JSON folders, frames/s.
    robot, rate_hz, unit_length, stride
        Dataset parameters.
    robot_recording
        A recorded robot ``/joint_states`` file shown as a system, or None.
    reference
        ``"builtin"`` or paths of animation files / folders.
    generators
        Generator names to train and sample, in order.
    generator_params
        Per generator, its parameters (its ``[generators.params.NAME]`` table).
    seconds
        Seconds each generator produces.
    seed
        Seed of training and sampling.
    fgd
        The feature spaces and their scoring (:class:`FgdConfig`).
    split
        The held-out split (:class:`~gesturedata.evaluation.SplitSpec`: auto,
        leave-one-speaker-out, by-speaker or by-time).
    transition
        Playback of unit-based systems (``[playback] transition``: ``minjerk`` or ``none``).
    velocity
        The retarget velocity stage of the recordings (``[data] velocity``: ``plan``, the
        default, or ``rate-limit``; docs/retarget.md).
    questionnaire_files, questionnaire_systems, scale, alpha, correction
        Table 3 inputs.
    questionnaire_simulated
        ``[questionnaire] simulated = true`` declares the ratings simulated (the report says so).
    """

    source: Path | None
    recordings: tuple[Path, ...]
    fps: float | None
    robot: str
    rate_hz: float
    unit_length: int
    stride: int
    robot_recording: Path | None
    reference: str | tuple[Path, ...]
    generators: tuple[str, ...]
    generator_params: dict[str, TomlTable] = field(default_factory=dict)
    seconds: float = 300.0
    seed: int = 0
    fgd: FgdConfig = field(default_factory=FgdConfig)
    questionnaire_files: tuple[Path, ...] = ()
    questionnaire_systems: tuple[str, ...] = ()
    scale: str = "1-5"
    alpha: float = 0.05
    correction: str = "bonferroni"
    split: SplitSpec = field(default_factory=SplitSpec)
    transition: str = "minjerk"
    questionnaire_simulated: bool = False
    velocity: str = "plan"

    def to_dict(self) -> ConfigRecord:
        """JSON-ready view (paths as strings) for the report's provenance."""
        return {
            "source": None if self.source is None else str(self.source),
            "recordings": [str(p) for p in self.recordings],
            "fps": self.fps,
            "robot": self.robot,
            "rate_hz": self.rate_hz,
            "velocity": self.velocity,
            "unit_length": self.unit_length,
            "stride": self.stride,
            "robot_recording": None if self.robot_recording is None else str(self.robot_recording),
            "reference": self.reference
            if isinstance(self.reference, str)
            else [str(p) for p in self.reference],
            "generators": list(self.generators),
            "generator_params": self.generator_params,
            "seconds": self.seconds,
            "seed": self.seed,
            "fgd": self.fgd.to_dict(),
            "questionnaire_files": [str(p) for p in self.questionnaire_files],
            "questionnaire_systems": list(self.questionnaire_systems),
            "scale": self.scale,
            "alpha": self.alpha,
            "correction": self.correction,
            "questionnaire_simulated": self.questionnaire_simulated,
            "split": {
                "method": self.split.method,
                "fraction": self.split.fraction,
                "test_speakers": list(self.split.test_speakers),
                "seed": self.split.seed,
            },
            "transition": self.transition,
        }


def load_config(path: str | Path, *, root: str | Path | None = None) -> ReportConfig:
    """Read and validate a report configuration.

    Parameters
    ----------
    path
        The TOML file.
    root
        Folder that relative paths are resolved against (default: the parent of the file's
        folder, i.e. the project root for ``reports/report.toml``).

    Raises
    ------
    ConfigError
        Listing every problem found, each naming its key.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(
            f"report configuration {path} does not exist; pass --config with a TOML file "
            "(the default is reports/report.toml)",
            path=path,
        )
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path} is not valid TOML: {err}", path=path) from err
    base = Path(root) if root is not None else path.resolve().parent.parent
    return _validate(doc, source=path, base=base)


def _validate(doc: TomlTable, *, source: Path, base: Path) -> ReportConfig:
    problems: list[str] = []
    for key in doc:
        if key not in _KNOWN_SECTIONS:
            problems.append(
                f"unknown section [{key}] (known: {', '.join(sorted(_KNOWN_SECTIONS))})"
            )
    sections = {name: _section(doc, name, problems) for name in _SECTION_ORDER}
    data = _data_section(sections["data"], base, problems)
    reference = _reference_section(sections["reference"], base, problems)
    gens = _generators_section(sections["generators"], problems)
    fgd = _fgd_section(sections["fgd"], problems)
    split = _split_section(sections["split"], problems)
    transition = sections["playback"].get("transition", "minjerk")
    if transition not in ("minjerk", "none"):
        problems.append(f"playback.transition: {transition!r} is not minjerk or none")
    quest = _questionnaire_section(sections["questionnaire"], base, problems)
    if problems:
        listing = "\n  - ".join(problems)
        raise ConfigError(
            f"{source} has {len(problems)} problem(s); fix them and run again:\n  - {listing}",
            path=source,
        )
    return ReportConfig(
        source=source,
        recordings=data.recordings,
        fps=data.fps,
        robot=data.robot,
        rate_hz=data.rate_hz,
        unit_length=data.unit_length,
        stride=data.stride,
        velocity=data.velocity,
        robot_recording=data.robot_recording,
        reference=reference,
        generators=gens.names,
        generator_params=gens.params,
        seconds=gens.seconds,
        seed=gens.seed,
        fgd=fgd,
        questionnaire_files=quest.files,
        questionnaire_systems=quest.systems,
        scale=quest.scale,
        alpha=quest.alpha,
        correction=quest.correction,
        split=split,
        transition=str(transition),
        questionnaire_simulated=quest.simulated,
    )


_SECTION_ORDER = ("data", "reference", "generators", "fgd", "questionnaire", "split", "playback")


@dataclass(frozen=True)
class _DataSection:
    """``[data]``, validated."""

    recordings: tuple[Path, ...]
    robot_recording: Path | None
    robot: str
    rate_hz: float
    fps: float | None
    velocity: str
    unit_length: int
    stride: int


def _data_section(data: Mapping[str, TomlValue], base: Path, problems: list[str]) -> _DataSection:
    recordings: list[Path] = []
    for pattern in _str_list(data.get("recordings", []), "data.recordings", problems):
        full = pattern if Path(pattern).is_absolute() else str(base / pattern)
        matches = sorted(glob.glob(full))
        if not matches:
            problems.append(f"data.recordings: {pattern!r} matches no file or folder")
        recordings.extend(Path(m) for m in matches)
    if not recordings and not any("data.recordings" in p for p in problems):
        problems.append("data.recordings is empty: name at least one recording")

    robot_recording: Path | None = None
    rr_value = data.get("robot_recording", "")
    if not isinstance(rr_value, str):
        problems.append('data.robot_recording must be a path string or ""')
    elif rr_value:
        robot_recording = _resolve(base, rr_value)
        if not robot_recording.exists():
            problems.append(f"data.robot_recording: {rr_value!r} does not exist")

    from gesturedata.robots import KNOWN_ROBOTS
    from gesturedata.types import DEFAULT_RATE_HZ

    robot = data.get("robot", "pepper")
    if robot not in KNOWN_ROBOTS:
        problems.append(f"data.robot: unknown robot {robot!r} (known: {', '.join(KNOWN_ROBOTS)})")
    rate_hz = _rate(data.get("rate_hz", DEFAULT_RATE_HZ), "data.rate_hz", problems)
    fps_value = data.get("fps")
    fps = None if fps_value is None else _rate(fps_value, "data.fps", problems)
    velocity = data.get("velocity", "plan")
    if velocity not in ("plan", "rate-limit"):
        problems.append(f'data.velocity: {velocity!r} is not "plan" or "rate-limit"')
    return _DataSection(
        recordings=tuple(recordings),
        robot_recording=robot_recording,
        robot=str(robot),
        rate_hz=rate_hz,
        fps=fps,
        velocity=str(velocity),
        unit_length=_positive_int(data.get("unit_length", 4), "data.unit_length", problems),
        stride=_positive_int(data.get("stride", 4), "data.stride", problems),
    )


def _reference_section(
    ref: Mapping[str, TomlValue], base: Path, problems: list[str]
) -> str | tuple[Path, ...]:
    ref_value = ref.get("animations", "builtin")
    if ref_value == "builtin":
        return "builtin"
    paths = []
    for p in _str_list(
        ref_value if isinstance(ref_value, list) else [ref_value], "reference.animations", problems
    ):
        rp = _resolve(base, p)
        if not rp.exists():
            problems.append(f"reference.animations: {p!r} does not exist")
        paths.append(rp)
    return tuple(paths)


@dataclass(frozen=True)
class _GeneratorsSection:
    """``[generators]``, validated."""

    names: tuple[str, ...]
    params: dict[str, TomlTable]
    seconds: float
    seed: int


def _generators_section(gens: Mapping[str, TomlValue], problems: list[str]) -> _GeneratorsSection:
    from gesturedata.generators.registry import available_generators

    installed = {g.name: g for g in available_generators()}
    names = tuple(_str_list(gens.get("names", []), "generators.names", problems))
    for name in names:
        if name not in installed:
            problems.append(
                f"generators.names: unknown generator {name!r} (installed: "
                f"{', '.join(sorted(installed)) or 'none'})"
            )
    params = gens.get("params", {})
    if not isinstance(params, dict):
        problems.append("generators.params must be a table of tables")
        params = {}
    tables: dict[str, TomlTable] = {}
    for name, table in params.items():
        if name not in names:
            problems.append(f"generators.params.{name}: {name!r} is not in generators.names")
        if isinstance(table, dict):
            tables[name] = dict(table)
        else:
            problems.append(f"generators.params.{name} must be a table, got {table!r}")
    seconds = _positive(gens.get("seconds", 300.0), "generators.seconds", problems)
    seed = _int(gens.get("seed", 0), "generators.seed", problems)
    return _GeneratorsSection(names, tables, seconds, seed)


def _fgd_section(fgd: Mapping[str, TomlValue], problems: list[str]) -> FgdConfig:
    from gesturedata.evaluation.spaces import available_spaces

    n_components = _positive_int(fgd.get("n_components", 16), "fgd.n_components", problems)
    covariance_type = fgd.get("covariance_type", "full")
    repeats = _positive_int(fgd.get("repeats", 10), "fgd.repeats", problems)
    seed = _int(fgd.get("seed", 0), "fgd.seed", problems)
    spaces = fgd.get("spaces", list(DEFAULT_SPACES))
    known_spaces = available_spaces()
    for name in _str_list(spaces, "fgd.spaces", problems):
        if name not in known_spaces:
            problems.append(f"fgd.spaces: unknown feature space {name!r} (known: {known_spaces})")
    spaces = list(spaces) if isinstance(spaces, list) else []
    default_space = fgd.get("default_space", DEFAULT_SPACE)
    if default_space not in spaces:
        problems.append(f"fgd.default_space {default_space!r} is not in fgd.spaces {spaces}")
    bootstrap = _positive_int(fgd.get("bootstrap", 200), "fgd.bootstrap", problems)
    window = fgd.get("window", 0)
    if isinstance(window, bool) or not isinstance(window, int) or window < 0:
        problems.append(f"fgd.window must be a whole number of frames >= 0, got {window!r}")
        window = 0
    if covariance_type not in ("full", "diag", "tied", "spherical"):
        problems.append(
            f"fgd.covariance_type: {covariance_type!r} is not one of full, diag, tied, spherical"
        )
    return FgdConfig(
        n_components=n_components, covariance_type=str(covariance_type), repeats=repeats,
        seed=seed, spaces=tuple(str(x) for x in spaces), default_space=str(default_space),
        bootstrap=bootstrap, window=window,
    )  # fmt: skip


def _split_section(split: Mapping[str, TomlValue], problems: list[str]) -> SplitSpec:
    from gesturedata.evaluation.split import LOSO

    method = split.get("method", "auto")
    fraction = split.get("fraction", 0.3)
    if method == "none":
        problems.append(
            'split.method: "none" is for `gesturedata evaluate --split none` (systems trained '
            "elsewhere, scored on all of --real); the report trains its generators on the train "
            "part, so it needs a split: auto, leave-one-speaker-out, by-speaker or by-time"
        )
    elif method not in ("auto", LOSO, "by-speaker", "by-time"):
        problems.append(
            f"split.method: {method!r} is not one of auto, leave-one-speaker-out, by-speaker, "
            "by-time"
        )
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0 < fraction < 1:
        problems.append(f"split.fraction must be between 0 and 1, got {fraction!r}")
        fraction = 0.3
    test_speakers = _str_list(split.get("test_speakers", []), "split.test_speakers", problems)
    seed = _int(split.get("seed", 0), "split.seed", problems)
    if problems:
        return SplitSpec()  # not used: the configuration is refused
    return SplitSpec(str(method), float(fraction), tuple(test_speakers), seed)


@dataclass(frozen=True)
class _QuestionnaireSection:
    """``[questionnaire]``, validated."""

    files: tuple[Path, ...]
    systems: tuple[str, ...]
    scale: str
    alpha: float
    correction: str
    simulated: bool


def _questionnaire_section(
    quest: Mapping[str, TomlValue], base: Path, problems: list[str]
) -> _QuestionnaireSection:
    simulated = quest.get("simulated", False)
    if not isinstance(simulated, bool):
        problems.append(f"questionnaire.simulated must be true or false, got {simulated!r}")
        simulated = False
    files: list[Path] = []
    for p in _str_list(quest.get("files", []), "questionnaire.files", problems):
        qp = _resolve(base, p)
        if not qp.exists():
            problems.append(f"questionnaire.files: {p!r} does not exist")
        files.append(qp)
    systems = tuple(_str_list(quest.get("systems", []), "questionnaire.systems", problems))
    if files and len(systems) != 2:
        problems.append(
            f"questionnaire.systems must name exactly two systems to compare, got {list(systems)}"
        )
    correction = quest.get("correction", "bonferroni")
    if correction not in ("bonferroni", "holm"):
        problems.append(f"questionnaire.correction: {correction!r} is not bonferroni or holm")
    alpha = quest.get("alpha", 0.05)
    if not isinstance(alpha, (int, float)) or not 0 < alpha < 1:
        problems.append(f"questionnaire.alpha must be in (0, 1), got {alpha!r}")
        alpha = 0.05
    return _QuestionnaireSection(
        files=tuple(files), systems=systems, scale=str(quest.get("scale", "1-5")),
        alpha=float(alpha), correction=str(correction), simulated=bool(simulated),
    )  # fmt: skip


def _int(value: TomlValue, key: str, problems: list[str]) -> int:
    if not isinstance(value, int) or isinstance(value, bool):
        problems.append(f"{key} must be an integer, got {value!r}")
        return 0
    return value


def _section(doc: TomlTable, name: str, problems: list[str]) -> TomlTable:
    value = doc.get(name, {})
    if not isinstance(value, dict):
        problems.append(f"[{name}] must be a table")
        return {}
    return value


def _resolve(base: Path, value: str) -> Path:
    p = Path(value)
    return p if p.is_absolute() else base / p


def _str_list(value: TomlValue, key: str, problems: list[str]) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        problems.append(f"{key} must be a list of strings, got {value!r}")
        return []
    return [v for v in value if isinstance(v, str)]


def _positive(value: TomlValue, key: str, problems: list[str]) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        problems.append(f"{key} must be a positive number, got {value!r}")
        return 1.0
    return float(value)


def _rate(value: TomlValue, key: str, problems: list[str]) -> float:
    """A rate, Hz, checked as every rate option is (:func:`gesturedata.types.rate_hz_problem`)."""
    from gesturedata.types import DEFAULT_RATE_HZ, rate_hz_problem

    why = rate_hz_problem(value)
    if why is None and isinstance(value, (int, float)):  # a rate is a TOML integer or float
        return float(value)
    problems.append(f"{key}: {value!r} {why}")
    return DEFAULT_RATE_HZ


def _positive_int(value: TomlValue, key: str, problems: list[str]) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        problems.append(f"{key} must be a positive integer, got {value!r}")
        return 1
    return value
