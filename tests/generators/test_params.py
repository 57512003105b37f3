"""Generator parameters: ``--set key=value`` parsing, type conversion and invalid keys."""

from __future__ import annotations

import pytest

from gesturedata.errors import ModelError
from gesturedata.generators.base import coerce_params, parse_assignments
from gesturedata.generators.gan import GANGenerator
from gesturedata.generators.gmm import GMMGenerator

DEFAULTS = {"epochs": 10, "lr": 0.001, "tanh": True, "mode": "full"}


def test_parse_assignments_splits_on_the_first_equals_sign() -> None:
    assert parse_assignments(["epochs=5", "mode=a=b", " lr =1e-3", "mode2="]) == {
        "epochs": "5",
        "mode": "a=b",
        "lr": "1e-3",
        "mode2": "",
    }


@pytest.mark.parametrize("item", ["epochs", "=5", "  =x"])
def test_parse_assignments_rejects_items_without_a_key(item: str) -> None:
    with pytest.raises(ModelError, match="not of the form key=value"):
        parse_assignments([item])


def test_parse_assignments_rejects_a_key_given_twice() -> None:
    with pytest.raises(ModelError, match="'epochs' twice"):
        parse_assignments(["epochs=1", "epochs=2"])


def test_strings_are_converted_to_the_defaults_types() -> None:
    got = coerce_params("x", DEFAULTS, {"epochs": "5", "lr": "2e-4", "tanh": "no", "mode": "7"})
    assert got == {"epochs": 5, "lr": 2e-4, "tanh": False, "mode": "7"}
    assert type(got["epochs"]) is int and type(got["lr"]) is float
    assert coerce_params("x", DEFAULTS, {"lr": 1}) == {**DEFAULTS, "lr": 1.0}
    assert coerce_params("x", DEFAULTS, {}) == DEFAULTS


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("epochs", "5.5", "epochs='5.5' is not a valid int"),
        ("epochs", 5.0, "must be of type int"),
        ("lr", "fast", "lr='fast' is not a valid float"),
        ("lr", "nan", "must be a finite number"),
        ("tanh", "maybe", "tanh='maybe' is not a valid bool"),
        ("tanh", 1, "must be of type bool"),
    ],
)
def test_bad_values_name_the_parameter(key: str, value: object, message: str) -> None:
    with pytest.raises(ModelError, match=message) as err:
        coerce_params("x", DEFAULTS, {key: value})
    assert err.value.field == key


def test_unknown_keys_list_the_valid_ones() -> None:
    with pytest.raises(ModelError) as err:
        GANGenerator(epochz=3)
    msg = str(err.value)
    assert "generator 'gan' has no parameter 'epochz'" in msg
    for key in GANGenerator.parameters():
        assert key in msg
    assert err.value.field == "epochz"


def test_generators_validate_ranges() -> None:
    with pytest.raises(ModelError, match="covariance_type must be one of full, tied, diag"):
        GMMGenerator(covariance_type="wide")
    with pytest.raises(ModelError, match="n_components must be at least 1"):
        GMMGenerator(n_components=0)
    with pytest.raises(ModelError, match="lr > 0"):
        GANGenerator(lr=-1.0)
    assert GMMGenerator(n_components=3).describe() == {
        "name": "gmm",
        "params": {**GMMGenerator.parameters(), "n_components": 3},
    }
