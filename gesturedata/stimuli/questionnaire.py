"""The questionnaire of a study page: Likert scale and items, from a small TOML file.

Format (every key but ``items`` optional)::

    title = "How does the robot move?"
    instructions = "Watch each video to the end, then rate it."
    require_full_view = true        # rating opens once the video has played to its end

    [scale]
    low = 1
    high = 5
    labels = ["strongly disagree", "disagree", "neither", "agree", "strongly agree"]

    [[items]]
    id = "naturalness"              # the item name in the ratings CSV and in Table 3
    text = "The gestures look natural."

Without a file the questionnaire is Zabala et al.'s: naturalness, fluency, appropriateness,
variability, synchronisation and liking on a five-point scale.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gesturedata.errors import ConfigError

__all__ = ["DEFAULT_QUESTIONNAIRE", "Item", "Questionnaire", "read_questionnaire_toml"]

_ID = re.compile(r"^[A-Za-z][A-Za-z0-9_.-]{0,63}$")


@dataclass(frozen=True)
class Item:
    """One Likert item: ``id`` (the CSV's item name) and the wording shown."""

    id: str
    text: str


@dataclass(frozen=True)
class Questionnaire:
    """Scale and items of a study page.

    Attributes
    ----------
    title, instructions
        Shown on the first screen.
    low, high
        The integer Likert scale ``low … high``.
    labels
        One label per scale point (``high - low + 1``), or empty for numbers only.
    items
        The items, in the order asked.
    require_full_view
        Rating opens only once the clip has played to its end.
    """

    title: str
    instructions: str
    low: int
    high: int
    labels: tuple[str, ...]
    items: tuple[Item, ...]
    require_full_view: bool = True

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able form (for the page and the manifest)."""
        return {
            "title": self.title,
            "instructions": self.instructions,
            "scale": {"low": self.low, "high": self.high, "labels": list(self.labels)},
            "items": [{"id": i.id, "text": i.text} for i in self.items],
            "require_full_view": self.require_full_view,
        }


DEFAULT_QUESTIONNAIRE = Questionnaire(
    title="How does the robot gesture?",
    instructions="Watch each video to the end, then say how much you agree with each sentence "
    "about the robot's gestures.",
    low=1,
    high=5,
    labels=(
        "strongly disagree",
        "disagree",
        "neither agree nor disagree",
        "agree",
        "strongly agree",
    ),
    items=(
        Item("naturalness", "The gestures look natural."),
        Item("fluency", "The gestures are fluent."),
        Item("appropriateness", "The gestures are appropriate for accompanying speech."),
        Item("variability", "The gestures are varied."),
        Item("synchronization", "The gestures are synchronised with the speech."),
        Item("liking", "I like the gestures the robot makes."),
    ),
)
"""Zabala et al. (2022)'s six items on a five-point scale."""


def _fail(path: Path, what: str, value: object = None) -> ConfigError:
    return ConfigError(f"{path}: {what}", path=path, field="questionnaire", value=value)


def read_questionnaire_toml(path: str | Path) -> Questionnaire:
    """Read a questionnaire TOML file (format in the module docstring).

    Raises
    ------
    ConfigError
        Unreadable TOML, no items, a bad scale, repeated or malformed item ids, or labels that
        do not match the scale; the message names the file and the key.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise _fail(path, f"cannot read the questionnaire ({err})") from err
    scale = doc.get("scale", {})
    low, high = scale.get("low", 1), scale.get("high", 5)
    if not (isinstance(low, int) and isinstance(high, int)) or low >= high or high - low > 20:
        raise _fail(path, f"[scale] needs integers low < high (at most 21 points), got {low}, "
                    f"{high}", (low, high))  # fmt: skip
    labels = tuple(str(x) for x in scale.get("labels", ()))
    if labels and len(labels) != high - low + 1:
        raise _fail(
            path,
            f"[scale] labels has {len(labels)} entries; the scale {low}-{high} has "
            f"{high - low + 1} points",
            len(labels),
        )
    raw = doc.get("items")
    if not isinstance(raw, list) or not raw:
        raise _fail(path, "no [[items]]; give at least one item with an id and a text")
    items: list[Item] = []
    for k, it in enumerate(raw):
        ident, text = (it.get("id"), it.get("text")) if isinstance(it, dict) else (None, None)
        if not isinstance(ident, str) or not _ID.match(ident) or not isinstance(text, str):
            raise _fail(
                path,
                f"item {k + 1} needs id (a letter, then letters, digits, _ . -) and text, got "
                f"{it!r}",
                it,
            )
        if any(i.id == ident for i in items):
            raise _fail(path, f"item id {ident!r} is given twice", ident)
        items.append(Item(ident, text.strip()))
    return Questionnaire(
        title=str(doc.get("title", DEFAULT_QUESTIONNAIRE.title)),
        instructions=str(doc.get("instructions", DEFAULT_QUESTIONNAIRE.instructions)),
        low=low,
        high=high,
        labels=labels,
        items=tuple(items),
        require_full_view=bool(doc.get("require_full_view", True)),
    )
