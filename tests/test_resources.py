"""Shipped files (configs, the zoo manifest) are found from a checkout and from an installed
wheel's package data alike."""

from __future__ import annotations

import importlib.resources
from pathlib import Path

from fcbv import config, zoo
from fcbv.config import REPO_ROOT, find_config, resource


def test_a_checkout_reads_its_own_files() -> None:
    assert config.is_checkout()
    assert resource("configs/sim/demo.yaml") == REPO_ROOT / "configs" / "sim" / "demo.yaml"
    assert resource("configs/no-such.yaml") is None
    assert zoo.manifest_path() == REPO_ROOT / "checkpoints" / "manifest.json"


def test_an_installed_package_reads_its_package_data(tmp_path: Path, monkeypatch) -> None:
    package = tmp_path / "site-packages" / "fcbv"
    (package / config.PACKAGE_DATA / "configs" / "sim").mkdir(parents=True)
    (package / config.PACKAGE_DATA / "configs" / "sim" / "demo.yaml").write_text("camera: {}\n")
    (package / config.PACKAGE_DATA / "checkpoints").mkdir()
    (package / config.PACKAGE_DATA / "checkpoints" / "manifest.json").write_text('{"models": []}')
    monkeypatch.setattr(config, "is_checkout", lambda: False)
    monkeypatch.setattr(importlib.resources, "files", lambda name: package if name == "fcbv" else None)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("FCBV_ZOO_MANIFEST", raising=False)
    assert find_config("configs/sim/demo.yaml") == package / "_data" / "configs" / "sim" / "demo.yaml"
    assert zoo.manifest_path() == package / "_data" / "checkpoints" / "manifest.json"
    assert resource("configs/missing.yaml") is None
    (tmp_path / "configs" / "sim").mkdir(parents=True)
    (tmp_path / "configs" / "sim" / "demo.yaml").write_text("camera: {}\n")
    assert find_config("configs/sim/demo.yaml") == tmp_path / "configs" / "sim" / "demo.yaml"  # the user's own first

