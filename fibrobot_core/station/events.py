"""The station's events (psygnal: plain Python, no Qt; the GUI re-emits them as Qt signals).

Each fires on the thread that does the work: the thread that calls the
station's method (the station has no thread of its own), except ``stopped``,
which fires on the thread that called :meth:`Station.stop_all`.
"""

from __future__ import annotations

from dataclasses import dataclass

from psygnal import Signal

from fibrobot_core.automation.sequence import SequenceEvents


@dataclass(frozen=True)
class StationState:
    """What the front ends show of the open station (sent with ``opened``): never the devices themselves."""

    mode: str
    profile_name: str
    simulated: bool
    manipulators: tuple[str, ...]
    cameras: tuple[str, ...]
    image_shape: tuple[int, ...]
    frames: object | None  # RigFrames of the calibrations in use (None: not calibrated yet)
    missing: tuple[str, ...]  # manipulators the mode needs without a calibration at ``zoom``
    zoom: float  # the zoom the calibrations in use hold for
    calibration_store: str | None  # the folder the calibrations are kept in
    run_folder: str | None
    significant_bits: tuple[int, ...] = ()  # each camera's (its pixel format: 8 Mono8, 12 Mono12, ...)
    unreferenced: tuple[str, ...] = ()  # axes whose positions are unknown until referenced (Rig > Reference)
    controllers: tuple[tuple[str, tuple[str, ...]], ...] = ()  # each controller's name and its axes


class StationEvents(SequenceEvents):
    """The cycle's events (step, progress, proposal, detected, target, finished, log) and the station's."""

    opened = Signal(object)  # StationState: after opening, a mode switch or a new calibration
    frames_taken = Signal(str, list)  # why, the full frames a cycle's decision was made on
    detection = Signal(object, float)  # Detection (detect(): Detect once), seconds it took
    refused = Signal(str)  # a cycle that could not start, and why
    referenced = Signal(list)  # AxisReference of each axis referenced (reference())
    positions = Signal(dict)  # axis name -> position (µm or degrees)
    connections = Signal(dict)  # controller name -> connected
    frame_counts = Signal(dict)  # camera name -> {"grabbed", "stale", "dropped"} frames so far
    imaging = Signal(dict)  # zoom, um_per_px, focus_steps, zoom_range, exposure_us, gain_db, backlight_percent, ...
    mode_changed = Signal(str)  # the mode in use (after a switch, or the one kept when it was refused)
    vision_applied = Signal(object)  # VisionParams an imaging profile brought
    run_started = Signal(str)  # a new run folder
    status = Signal(str)  # a sentence for the operator
    error = Signal(str)  # a sentence for the operator: what went wrong and what to do
    stopped = Signal(str, list)  # why, problems met while stopping (empty: every axis stopped)
    resumed = Signal()
    skips = Signal(list)  # the skip list's SkippedTargets, after every change (a failure, Clear, a new sample)
    session_state = Signal(str, str)  # a session's "running" (its goal), "paused" or "ended" (why)
    session_progress = Signal(dict)  # successes, attempts, until_success, max_attempts: after each attempt
