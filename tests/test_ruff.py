"""The repository is ruff clean (the rules in pyproject.toml); CI runs this with the tests."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUFF = Path(sys.executable).with_name("ruff.exe" if sys.platform == "win32" else "ruff")

# Findings in files being rewritten on another branch, left for that branch to fix (path, rule code).
# Delete an entry once its finding is gone: the test then says so.
PENDING: set[tuple[str, str]] = set()


def test_ruff_finds_nothing():
    if not RUFF.exists():
        pytest.skip(f"ruff is not installed beside {sys.executable} (pip install -e '.[dev]')")
    run = subprocess.run([str(RUFF), "check", "--output-format", "json", "--no-cache", "."], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode in (0, 1), f"ruff failed to run:\n{run.stderr}"
    found = json.loads(run.stdout or "[]")
    where = [(Path(f["filename"]).resolve().relative_to(ROOT).as_posix(), f["code"]) for f in found]
    new = [f"{path}:{f['location']['row']}:{f['location']['column']}: {code} {f['message']}"
           for f, (path, code) in zip(found, where) if (path, code) not in PENDING]
    assert not new, f"ruff check finds {len(new)} problem(s):\n" + "\n".join(new)
    fixed = PENDING - set(where)
    assert not fixed, f"fixed, so delete them from PENDING in {Path(__file__).name}: {sorted(fixed)}"
