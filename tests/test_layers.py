"""The layers of pyproject.toml's [tool.importlinter] hold (as CI checks them:
``lint-imports``), and every package of fibrobot_core has its place in them."""

from __future__ import annotations

import pkgutil
import subprocess
import sys
import tomllib
from pathlib import Path

import fibrobot_core

ROOT = Path(__file__).resolve().parents[1]


def test_lint_imports_keeps_every_contract():
    lint = Path(sys.executable).with_name("lint-imports")
    assert lint.exists(), f"no {lint}: install the dev extra (pip install -e \".[dev]\")"
    proc = subprocess.run([str(lint), "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_every_core_package_has_its_place_in_the_layers():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
    (layers,) = [c["layers"] for c in config["contracts"] if c["type"] == "layers"]
    placed = {name.strip() for layer in layers for name in layer.split("|")}
    packages = {f"fibrobot_core.{m.name}" for m in pkgutil.iter_modules(fibrobot_core.__path__)}
    assert packages - placed == set(), "add them to the layers contract in pyproject.toml"
