"""The File menu's work on the main window: run folders opened into the results, the results
exported as CSV, screenshots (mixed into :class:`fibrobot_gui.main_window.MainWindow`)."""

from __future__ import annotations

from pathlib import Path

from fibrobot_core.errors import FibrobotError
from fibrobot_gui.screenshot import grab_window
from fibrobot_gui.widgets.results_panel import read_run, run_tests


class FileActions:
    """Needs the window's ``session``, ``results_panel``, ``histograms``, ``docks``, ``_log`` and ``_error``."""

    def _runs_folder(self) -> str:
        state = self.session.state
        return str(Path(state.run_folder).parent) if state is not None and state.run_folder else "."

    def open_run(self, folder=None) -> None:
        """A run folder's cycles in the results table and histograms (read back from cycles.jsonl), its force
        tests in the tests' histograms (the operator's exclusions from the record beside it)."""
        if folder is None:
            from PySide6.QtWidgets import QFileDialog

            folder = QFileDialog.getExistingDirectory(self, "Open run folder", self._runs_folder())
            if not folder:
                return
        try:
            rows, bad = read_run(folder)
        except FibrobotError as exc:
            self._error(str(exc))
            return
        self.shown_run = Path(folder)
        self.results_panel.show_rows(rows)
        self.histograms.show_run(run_tests(folder, rows))  # its force tests, with the record's exclusions
        skipped = f"; {bad} unreadable line(s) skipped" if bad else ""
        self._log(f"Run folder {folder} opened: {len(rows)} cycles{skipped}.", "warning" if bad else "info")
        self.docks["results"].setWindowTitle(f"Results — {Path(folder).name} (opened; a new cycle brings back "
                                             "this run's)")

    def export_csv(self, path: str | None = None) -> None:
        """The rows the table shows (this run's, or the run folder opened) written as CSV."""
        if path is None:
            from PySide6.QtWidgets import QFileDialog

            path, _ = QFileDialog.getSaveFileName(self, "Export results", "results.csv", "CSV (*.csv)")
            if not path:
                return
        try:
            n = self.results_panel.export_csv(path)
        except OSError as exc:
            self._error(f"results not exported to {path}: {exc.strerror or exc}")
            return
        source = f"the run folder {self.shown_run.name}" if self.shown_run is not None else "this run"
        self._log(f"{n} result row{'s' if n != 1 else ''} of {source} exported to {path}.")
        self.statusBar().showMessage(f"{n} rows exported to {path}")

    def save_screenshot(self, path: str | None = None) -> None:
        """The window as it was when asked, taken before the file dialog opens (never the dialog, nor
        the menu: Qt's own drawing of the window, with the 3D view's rendering painted in)."""
        shot = grab_window(self, from_screen=False)
        if path is None:
            from PySide6.QtWidgets import QFileDialog

            path, _ = QFileDialog.getSaveFileName(self, "Save screenshot", "fibrobot.png", "PNG (*.png)")
            if not path:
                return
        from fibrobot_gui.image_files import save_png

        try:
            save_png(shot, path)  # (through the one atomic writer)
        except OSError as exc:
            self._error(f"the screenshot was not saved to {path} ({exc.strerror or exc}): choose a writable "
                        ".png file")
            return
        self._log(f"Screenshot saved to {path}.")
