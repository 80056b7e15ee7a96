"""Warnings about a frame, each with a stable code.

A :class:`FrameWarning` is a ``str`` (the sentence the user reads, as every
warning has been) with a ``code`` that scripts can rely on; the analysis's
JSON lists the codes as ``warning_codes``, beside the sentences in
``warnings``, one code per sentence in the same order.  The codes are
documented in ``docs/vision.md`` and never change meaning.
"""

from __future__ import annotations

OTHER = "other"  # a warning given as a plain string

CODES = {
    "colour-converted": "a colour image was converted to luminance",
    "background-not-dark": "the background is not dark: not the crossed-polarizer backlight the analysis expects",
    "inverted": "dark objects on a bright background: an inverted or bright-field frame",
    "not-sparse": "most of the frame is above the background: not fibers on a backlight",
    "no-flat-field": "illumination.method is 'flat-field' but there is no flat field; the estimate was used",
    "flat-field-shape": "the flat field is of another frame size; the estimate was used",
    "bit-depth-12-high": "16-bit frame read as 12-bit data aligned high (every value a multiple of 16)",
    "bit-depth-12-low": "16-bit frame read as 12-bit data aligned low (no value above 4095)",
    "bit-depth-metadata": "16-bit frame read with the significant bits its TIFF metadata gives",
    OTHER: "a warning without a code of its own",
}


class FrameWarning(str):
    """A warning sentence with a stable ``code`` (one of :data:`CODES`)."""

    code: str

    def __new__(cls, code: str, message: str) -> FrameWarning:
        if code not in CODES:
            raise ValueError(f"unknown warning code {code!r}")
        self = super().__new__(cls, message)
        self.code = code
        return self

    def __reduce__(self):  # pickles (batch analysis in processes) keep the code
        return (FrameWarning, (self.code, str(self)))


def code_of(warning: str) -> str:
    """The stable code of a warning (``"other"`` for a plain string)."""
    return getattr(warning, "code", OTHER)
