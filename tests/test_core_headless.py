"""fibrobot_core stays headless: no Qt, pyqtgraph or VTK, not even indirectly,
and importing any of its modules has no side effects."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import fibrobot_core

FORBIDDEN = ("PySide6", "PyQt5", "PyQt6", "pyqtgraph", "vtk", "vtkmodules", "fibrobot_gui")


def all_core_modules():
    return sorted(m.name for m in pkgutil.walk_packages(fibrobot_core.__path__, "fibrobot_core."))


def test_importing_every_core_module_pulls_in_no_gui_library(tmp_path):
    modules = all_core_modules()
    assert "fibrobot_core.analysis.image" in modules
    code = (
        "import sys, threading, os\n"
        f"mods = {modules!r}\n"
        "before = set(os.listdir('.'))\n"
        "n_threads = threading.active_count()\n"
        "for m in mods: __import__(m)\n"
        f"bad = sorted(k for k in sys.modules if k.split('.')[0] in {FORBIDDEN!r})\n"
        "assert not bad, bad\n"
        "assert threading.active_count() == n_threads, 'a core import started a thread'\n"
        "assert set(os.listdir('.')) == before, 'a core import wrote a file'\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
