"""Text-driven rule-based gestures (Ng-Thow-Hing et al.) as a generator for the report.

``fit`` learns nothing from the motion: it keeps the training data's joints, robot, frame rate and
unit length. ``sample`` speaks the project's own text corpus (:data:`CORPUS`, several paragraphs
of varied text with style tags; or the text of the ``text_file`` parameter) from a random
paragraph on, as long as ``n`` units need, and cuts the motion into units.

References
----------
Ng-Thow-Hing V. et al. "Synchronized gesture and speech production for humanoid robots".
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np
import numpy.typing as npt

from gesturedata.errors import ModelError
from gesturedata.generators.base import GeneratorBase, check_units, read_versioned_json, write_json
from gesturedata.types import UnitSet

__all__ = ["CORPUS", "RulesGenerator"]

_FORMAT = 1
_META = "rules_generator.json"

CORPUS: tuple[str, ...] = (
    "Hello everyone, and welcome. Today I want to tell you about a small robot with a big idea. "
    "It was built in a tiny workshop, between a bakery and a bicycle shop.",
    "<excited>Imagine the moment it first stood up!</excited> The engineers were cheering, "
    "the lights were flashing, and nobody wanted to go home.",
    "<change> <calm>Of course, learning to move is slow. Every joint has limits, and every "
    "motion has to be planned carefully.</calm>",
    "We tried many things. Some worked, others failed completely. However, each mistake taught "
    "us something new about balance and timing.",
    "<change> Now think about your own hands when you speak. They rise, they point, they draw "
    "circles around the ideas you explain.",
    "<excited>That is what we are building: a partner that talks with its whole body, not "
    "only with its voice.</excited>",
    "<change> <calm>Thank you for listening. If you have questions, please wait until the end. "
    "Goodbye, and see you soon.</calm>",
)
"""The built-in text corpus the rules generator speaks (the project's own text)."""


class RulesGenerator(GeneratorBase):
    """Rule-based gestures from text (Ng-Thow-Hing et al.).

    Parameters
    ----------
    expressivity
        x in [0, 1] of the type selection.
    syllables_per_s
        Speaking rate of the timing estimate, syllables per second.
    text_file
        A UTF-8 text file to speak instead of the built-in corpus (paragraphs separated by
        blank lines); empty: the corpus.
    """

    name: ClassVar[str] = "rules"
    defaults: ClassVar[dict[str, Any]] = {
        "expressivity": 0.5,
        "syllables_per_s": 4.5,
        "text_file": "",
    }

    def __init__(self, **params: Any) -> None:
        from gesturedata.speech.select import check_expressivity
        from gesturedata.speech.text import SpeechError

        super().__init__(**params)
        try:
            check_expressivity(self.params["expressivity"])
        except SpeechError as err:
            raise ModelError(
                str(err), field="expressivity", value=self.params["expressivity"]
            ) from err
        self._meta: dict[str, Any] | None = None

    def _paragraphs(self) -> list[str]:
        path = self.params["text_file"]
        if not path:
            return list(CORPUS)
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as err:
            raise ModelError(f"rules text_file {path} cannot be read: {err}", path=path) from err
        paras = [p.strip() for p in text.split("\n\n") if p.strip()]
        if not paras:
            raise ModelError(f"rules text_file {path} holds no text", path=path)
        return paras

    def fit(self, units: UnitSet, rng: np.random.Generator) -> dict[str, Any]:
        """Keep joints, robot, rate and unit length; the motion itself is not used."""
        from gesturedata.speech.lexicon import REST

        arr = check_units(self.name, units)
        missing = [j for j in units.joints if j not in REST]
        if missing:
            raise ModelError(
                f"the rules generator drives Pepper's arm and head joints; the training data has "
                f"joints it does not know: {missing}",
                field="joints",
                value=missing,
            )
        self._paragraphs()
        self._meta = {
            "joints": list(units.joints),
            "robot": units.robot,
            "rate_hz": float(units.rate_hz),
            "unit_length": int(arr.shape[1]),
        }
        return {"paragraphs": len(self._paragraphs()), **self._meta}

    def sample(self, n: int, rng: np.random.Generator) -> npt.NDArray[np.float32]:
        """``n`` units (n, L, J) of the spoken corpus, from a random paragraph on (wrapping)."""
        from gesturedata.speech import SpeakOptions, speak

        if self._meta is None:
            raise ModelError("the rules generator is not trained; call fit or load first")
        if n < 0:
            raise ModelError(f"cannot sample {n} units", field="n", value=n)
        length = int(self._meta["unit_length"])
        joints = tuple(self._meta["joints"])
        paras = self._paragraphs()
        start = int(rng.integers(len(paras)))
        pieces: list[npt.NDArray[np.float64]] = []
        frames = 0
        k = 0
        while frames < n * length:
            res = speak(
                paras[(start + k) % len(paras)],
                SpeakOptions(syllables_per_s=self.params["syllables_per_s"], selection="sample"),
                expressivity=self.params["expressivity"],
                rate_hz=float(self._meta["rate_hz"]),
                seed=rng,
                robot=str(self._meta["robot"]),
            )
            t = res.trajectory
            cols = [t.joints.index(j) for j in joints]
            pieces.append(t.q[:, cols])
            frames += t.n_frames
            k += 1
        q = np.concatenate(pieces, axis=0) if pieces else np.zeros((0, len(joints)))
        return q[: n * length].reshape(n, length, len(joints)).astype(np.float32)

    def save(self, folder: Path) -> None:
        """Write ``rules_generator.json``."""
        if self._meta is None:
            raise ModelError("the rules generator is not trained; nothing to save")
        write_json(Path(folder) / _META, {"format": _FORMAT, "params": self.params, **self._meta})

    @classmethod
    def load(cls, folder: Path) -> Self:
        """Read what :meth:`save` wrote."""
        meta = read_versioned_json(
            Path(folder) / _META, "the rules model", _FORMAT, wording="expected"
        )
        model = cls(**meta["params"])
        model._meta = {k: meta[k] for k in ("joints", "robot", "rate_hz", "unit_length")}
        return model
