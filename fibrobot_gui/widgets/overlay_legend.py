"""The legend under the camera views: what each overlay colour means (:mod:`fibrobot_gui.palette`)."""

from __future__ import annotations

from PySide6.QtWidgets import QLabel, QSizePolicy

from fibrobot_gui import palette


def _swatch(rgb, words: str, mark: str = "━━") -> str:
    r, g, b = rgb[:3]
    return f"<span style='color:rgb({r},{g},{b}); font-weight:bold'>{mark}</span>&nbsp;{words}"


class OverlayLegend(QLabel):
    """One wrapped line of swatches; its height does not depend on what the views show."""

    def __init__(self, parent=None):
        super().__init__(parent)
        items = [_swatch(c, words) for c, words in palette.CLASSES.values()]
        items += [_swatch(palette.OUTLINE, "outline", "──"), _swatch(palette.END_POINTS, "end", "○"),
                  _swatch(palette.BRANCH_POINTS, "branch", "□")]
        items += [_swatch(c, f"{g} grasp point", "●") for g, c in palette.GRIPPERS.items()]
        items.append(_swatch((230, 230, 230), "forced point (hollow)", "○"))
        self.setText("&nbsp;&nbsp; ".join(items))
        self.setWordWrap(True)
        self.setStyleSheet("QLabel { background: #15171b; color: #ddd; padding: 3px 6px; }")
        self.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Fixed)
        self.setToolTip("The overlays' colours: each means one thing. A fiber is green only when the rules "
                        "found it graspable (Detect, a cycle, or the wet mode's live analysis).")
