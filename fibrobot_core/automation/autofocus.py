"""Autofocus on the sample plane: a focus sweep, coarse then finer, scored by the frames' sharpness.

The sharpness of a backlit frame is its Tenengrad (the mean squared Sobel
gradient) after a 3x3 median, which takes out the hot and dead pixels and
most of the read noise (a hot pixel is as sharp at every focus, so it only
flattens the curve).  The sharpness falls off symmetrically on both sides
of focus, flat over the depth of field: the in-focus position is the middle
of the curve where it crosses a level between its floor and its peak,
taken at several levels (the median of the middles), which a flat top does
not bias.  Each pass sweeps around the last estimate with steps a fraction
of the curve's width there, until the steps are fine enough.

Every frame used is taken after the focus move stood still
(:meth:`ZoomFocus.wait_idle`) and exposed after that moment (its timestamp).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.params import param

#: the crossings' levels, as fractions of the way from the curve's floor to its peak
LEVELS = (0.4, 0.5, 0.6, 0.7)


@dataclass(frozen=True)
class AutofocusParams:
    """The focus sweep on the sample plane: its first sweep's points, the finer passes, and when a curve
    has a peak."""

    coarse_points: int = param(21, unit="", min=5, max=200, doc="focus positions of the first sweep over the range")
    points_across: int = param(12, unit="", min=6, max=100,
                               doc="a finer pass's steps across the curve's width at half its height")
    min_step: int = param(10, unit="steps", min=1, max=1000, doc="no pass finer than this")
    max_passes: int = param(4, unit="", min=1, max=10, doc="sweeps after the coarse one, at most")
    min_contrast: float = param(0.05, unit="", min=0.001, max=1.0,
                                doc="the curve's peak must exceed its floor by this fraction of the peak")
    downsample: int = param(2, unit="", min=1, max=8, doc="frames reduced by this factor (area average) before scoring")


@dataclass
class FocusSweep:
    """What one autofocus measured: each focus position's sharpness (the cameras' mean, each camera's
    curve scaled to its own peak), the in-focus position found and the curve's width at half height."""

    zoom: float
    samples: dict[int, float] = field(default_factory=dict)
    in_focus_steps: int | None = None
    width_steps: float | None = None
    frames: int = 0

    def to_document(self) -> dict:
        return {"zoom": self.zoom, "in_focus_steps": self.in_focus_steps, "width_steps": self.width_steps,
                "frames": self.frames, "curve": [[int(k), float(v)] for k, v in sorted(self.samples.items())]}


def sharpness(image: np.ndarray, downsample: int = 2) -> float:
    """Tenengrad of ``image`` (any bit depth) after a 3x3 median, on the frame reduced by ``downsample``."""
    a = np.asarray(image)
    if a.ndim != 2:
        raise BadInputError(f"sharpness needs a 2D grey frame, got shape {a.shape}")
    a = a.astype(np.float32)
    if downsample > 1:
        h, w = a.shape
        a = cv2.resize(a, (w // downsample, h // downsample), interpolation=cv2.INTER_AREA)
    a = cv2.medianBlur(a, 3)
    gx = cv2.Sobel(a, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(a, cv2.CV_32F, 0, 1, ksize=3)
    return float(np.mean(gx * gx + gy * gy))


def focus_centre(samples: dict[int, float], min_contrast: float = 0.05) -> tuple[float, float]:
    """(in-focus position, width at half height) of a sharpness curve, both in focus steps.

    Raises BadInputError when the curve is too flat or does not fall on both sides of its peak."""
    pos = np.array(sorted(samples), dtype=np.float64)
    val = np.array([samples[int(p)] for p in pos])
    k = int(np.argmax(val))
    peak, floor = float(val[k]), float(val.min())
    if peak <= 0 or (peak - floor) < min_contrast * peak:
        raise BadInputError(f"the frames' sharpness varies by only {100 * (peak - floor) / max(peak, 1e-12):.1f} % "
                            "over the focus sweep: nothing sharp in view (backlight on? a sample in view?), or a "
                            "depth of field wider than the focus range (autofocus at a higher zoom)")
    middles, widths = [], {}
    for level in LEVELS:
        cut = floor + level * (peak - floor)
        left = _crossing(pos, val, k, cut, -1)
        right = _crossing(pos, val, k, cut, +1)
        if left is None or right is None:
            continue
        middles.append((left + right) / 2)
        widths[level] = right - left
    if not middles:
        side = "near" if _crossing(pos, val, k, floor + 0.5 * (peak - floor), -1) is None else "far"
        raise BadInputError(f"the sharpness does not fall on the {side} side of its peak within the swept range: "
                            "focus not bracketed (widen the range or move the sample into view)")
    return float(np.median(middles)), float(widths.get(0.5, max(widths.values())))


def _crossing(pos: np.ndarray, val: np.ndarray, k: int, cut: float, way: int) -> float | None:
    """Going from the peak ``k`` towards ``way`` (-1, +1): where the curve first falls below ``cut``."""
    i = k
    while 0 <= i + way < len(pos):
        j = i + way
        if val[j] < cut:
            t = (val[i] - cut) / (val[i] - val[j])
            return float(pos[i] + t * (pos[j] - pos[i]))
        i = j
    return None


class Autofocus:
    """The focus sweep at the optics' current zoom, on ``cameras`` (their frames' mean sharpness).

    ``check()`` is called before each move (the stop latch's and the control's checkpoint: it raises to
    cancel); ``progress(message, fraction)`` hears each frame."""

    def __init__(self, optics, cameras, clock, params: AutofocusParams | None = None, *, check=None,
                 progress=None, focus_range: tuple[int, int] | None = None):
        self.optics, self.cameras, self.clock = optics, list(cameras), clock
        self.params = params or AutofocusParams()
        self.check = check or (lambda: None)
        self.progress = progress or (lambda message, fraction: None)
        lo, hi = focus_range or (0, optics.focus_range_steps())
        if not 0 <= lo < hi:
            raise BadInputError(f"focus range {lo} .. {hi} steps is empty")
        self.range = (int(lo), int(hi))
        self._per_camera: dict[int, list[float]] = {}

    def run(self) -> FocusSweep:
        p = self.params
        zoom = self.optics.zoom()
        sweep = FocusSweep(zoom=zoom)
        lo, hi = self.range
        coarse = np.linspace(lo, hi, p.coarse_points).round().astype(int)
        total = p.coarse_points + p.max_passes * (2 * p.points_across + 1)
        self._measure(sweep, coarse, total)
        step = (hi - lo) / (p.coarse_points - 1)
        for _ in range(p.max_passes):
            centre, width = focus_centre(self._curve(sweep), p.min_contrast)
            new_step = max(p.min_step, width / p.points_across)
            if new_step >= step * 0.75:  # no finer than what is there: done
                break
            span = max(1.3 * width, 2 * step)  # over the crossings at every level
            points = np.arange(centre - span / 2, centre + span / 2 + new_step / 2, new_step)
            self._measure(sweep, np.clip(points, lo, hi).round().astype(int), total)
            step = new_step
            if step <= p.min_step:
                break
        centre, width = focus_centre(self._curve(sweep), p.min_contrast)
        sweep.samples = self._curve(sweep)
        sweep.in_focus_steps, sweep.width_steps = int(round(centre)), width
        self._go(sweep.in_focus_steps)
        self.progress(f"zoom {zoom:.2f}: in focus at {sweep.in_focus_steps} focus steps", 1.0)
        return sweep

    def _measure(self, sweep: FocusSweep, positions, total: int) -> None:
        for steps in positions:
            steps = int(steps)
            if steps in self._per_camera:
                continue
            settled_at = self._go(steps)
            values = []
            for cam in self.cameras:
                # exposed after the focus stood still (the ones exposed during the move are discarded)
                frame = cam.grab_after(settled_at, max_stale=5)
                values.append(sharpness(frame.image, self.params.downsample))
            self._per_camera[steps] = values
            sweep.frames += len(values)
            self.progress(f"zoom {sweep.zoom:.2f}: focus {steps} steps", min(0.99, len(self._per_camera) / total))

    def _go(self, steps: int) -> float:
        """The focus moved to ``steps`` and stood still; returns the clock's time it did."""
        self.check()
        self.optics.move_focus(steps)
        self.optics.wait_idle(self.clock)
        return self.clock.now()

    def _curve(self, sweep: FocusSweep) -> dict[int, float]:
        """Each position's sharpness: the cameras' mean, each scaled to its own peak."""
        keys = sorted(self._per_camera)
        table = np.array([self._per_camera[k] for k in keys])
        table = table / np.maximum(table.max(axis=0, keepdims=True), 1e-12)
        return {k: float(v) for k, v in zip(keys, table.mean(axis=1))}
