"""The part-of-speech tagger is an explicit choice: the built-in one unless spaCy is named."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from gesturedata.speech import speak
from gesturedata.speech.pos import TAGGERS, BuiltinTagger, tagger
from gesturedata.speech.text import SpeechError


def test_an_installed_spacy_is_never_picked_silently(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # an importable package named spacy whose import would fail loudly: choosing the default
    # tagger must not even import it
    pkg = tmp_path / "spacy"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("raise RuntimeError('spacy imported')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "spacy", raising=False)
    assert isinstance(tagger(), BuiltinTagger)
    res = speak("Hello, it is a big pleasure to be here. Goodbye!")
    assert res.trajectory.provenance.steps[-1]["tagger"] == "builtin"
    assert "spacy" not in sys.modules
    with pytest.raises(RuntimeError, match="spacy imported"):
        tagger("spacy")  # named: then it is used


def test_unknown_or_unavailable_taggers_are_clear_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    assert TAGGERS == ("builtin", "spacy")
    with pytest.raises(SpeechError, match="unknown tagger 'auto'"):
        tagger("auto")
    import importlib.util

    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == "spacy" else real_find_spec(name, *a),
    )
    with pytest.raises(SpeechError, match=r"gesturedata\[spacy\]"):
        tagger("spacy")
