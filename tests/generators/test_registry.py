"""The entry-point registry: built-in and third-party generators, unavailable ones, bad names."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from generator_helpers import small_units
from plugin_factory import build_plugin

from gesturedata.errors import ModelError
from gesturedata.generators.gan import GANGenerator
from gesturedata.generators.gmm import GMMGenerator
from gesturedata.generators.registry import available_generators, load_generator


def test_builtin_generators_are_listed_with_package_and_version() -> None:
    infos = {i.name: i for i in available_generators()}
    assert {"gmm", "gan", "keypose", "rules"} <= set(infos)
    # the gan extra is optional: available exactly when torch can be imported here
    has_torch = importlib.util.find_spec("torch") is not None
    for name in ("gmm", "gan"):
        info = infos[name]
        assert info.package == "gesturedata"
        assert info.version and info.version[0].isdigit()
        if name == "gmm" or has_torch:
            assert info.available, info.error
            assert info.missing == []
        else:
            assert not info.available and info.missing == ["torch"]
    assert infos["gan"].install_hint == "pip install 'gesturedata[gan]'"
    assert load_generator("gmm") is GMMGenerator
    if has_torch:
        assert load_generator("gan") is GANGenerator


@pytest.mark.parametrize("name", ["keypose", "rules"])
def test_declared_builtin_whose_module_is_missing_is_unavailable_with_reason(name: str) -> None:
    info = {i.name: i for i in available_generators()}[name]
    module = f"gesturedata.generators.{name}"
    if importlib.util.find_spec(module) is not None:
        # the module has landed: it must then load like any other generator
        assert info.available, info.error
        assert load_generator(name).name == name
        return
    assert not info.available
    assert module in info.error and "missing" in info.error
    assert info.install_hint == "pip install --upgrade gesturedata"
    with pytest.raises(ModelError, match=f"generator '{name}'.*unavailable.*{module}"):
        load_generator(name)


def test_unknown_generator_lists_the_registered_names() -> None:
    with pytest.raises(ModelError, match=r"unknown generator 'gpt'.*gan.*gmm") as err:
        load_generator("gpt")
    assert err.value.field == "generator"


def test_third_party_entry_points_on_sys_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    site = build_plugin(tmp_path / "site", broken_entry=True)
    monkeypatch.syspath_prepend(str(site))
    infos = {i.name: i for i in available_generators()}
    boot = infos["bootstrap"]
    assert boot.available and boot.package == "gd-plugin-test" and boot.version == "0.3.1"
    assert boot.target == "gd_plugin_test:BootstrapGenerator"
    assert load_generator("bootstrap").__name__ == "BootstrapGenerator"

    absent = infos["needs_missing"]
    assert not absent.available
    assert absent.missing == ["gd_surely_absent_module"]
    assert absent.install_hint == "pip install 'gd-plugin-test[extra]'"
    with pytest.raises(ModelError, match=r"needs gd_surely_absent_module.*gd-plugin-test\[extra\]"):
        load_generator("needs_missing")

    broken = infos["broken"]
    assert not broken.available
    assert "gd_plugin_test.nowhere" in broken.error
    # the built-in generators are still listed beside the broken plug-in
    assert infos["gmm"].available
    assert infos["gan"].available is (importlib.util.find_spec("torch") is not None)


def test_plugin_that_is_not_a_generator_class(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    site = tmp_path / "site"
    (site / "gd_not_a_gen").mkdir(parents=True)
    (site / "gd_not_a_gen" / "__init__.py").write_text("def make():\n    return 1\n")
    info = site / "gd_not_a_gen-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: gd-not-a-gen\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[gesturedata.generators]\nodd = gd_not_a_gen:make\n")
    monkeypatch.syspath_prepend(str(site))
    odd = {i.name: i for i in available_generators()}["odd"]
    assert not odd.available and "not a generator class" in odd.error
    with pytest.raises(ModelError, match=r"'odd'.*unavailable.*not a generator class"):
        load_generator("odd")


def test_plugin_on_the_base_class_trains_and_generates_in_process(
    tmp_path: Path, dataset_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from gesturedata.dataset import read_dataset
    from gesturedata.generators import generate, read_model, train

    monkeypatch.syspath_prepend(str(build_plugin(tmp_path / "site")))
    with pytest.raises(ModelError, match=r"no parameter 'noise'.*noise_rad \(default 0\.05\)"):
        train(dataset_path, "meanpose", tmp_path / "m", params={"noise": "1"})
    model = train(dataset_path, "meanpose", tmp_path / "m", seed=1, params={"noise_rad": "0"})
    doc = read_model(model)
    assert doc["params"] == {"noise_rad": 0.0} and doc["package"] == "gd-plugin-test"
    out = generate(model, seconds=2.0, out=tmp_path / "d", seed=0)
    q = read_dataset(out).trajectory("meanpose").q
    # zero noise: every unit is the mean unit of the training data (within the limits)
    mean_unit = read_dataset(dataset_path).units.units.mean(axis=0)
    np.testing.assert_allclose(q[:4], mean_unit, atol=1e-5)
    np.testing.assert_allclose(q[4:8], mean_unit, atol=1e-5)


def test_gan_without_torch_is_unavailable_with_the_install_command(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "torch", None)  # what an environment without torch sees
    gan = {i.name: i for i in available_generators()}["gan"]
    assert not gan.available and gan.missing == ["torch"]
    assert gan.install_hint == "pip install 'gesturedata[gan]'"
    assert {i.name: i for i in available_generators()}["gmm"].available
    with pytest.raises(
        ModelError, match=r"needs torch.*install it with: pip install 'gesturedata\[gan\]'"
    ):
        load_generator("gan")
    with pytest.raises(ModelError, match=r"needs torch.*gesturedata\[gan\]"):
        GANGenerator(epochs=1).fit(small_units(8), np.random.default_rng(0))
