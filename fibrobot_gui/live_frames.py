"""The session's live frames: grabbed on the worker's timer, reduced to the views' size, and analysed
beside the acquisition (the newest frames only, at most ``LIVE_ANALYSIS_HZ`` per camera).

Each overlay is stamped with the :class:`~fibrobot_gui.overlays.ImageKey` of the frames it was
computed on: the view epoch as it was when they were grabbed.  The window moves the epoch on
(:meth:`LiveFrames.next_view`) whenever what the frames show changes, so an analysis still in
flight then is not drawn over the new image."""

from __future__ import annotations

import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np

from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.station.views import analyze_files, analyze_views, pixel_sizes_um
from fibrobot_gui.overlays import ImageKey, ViewOverlay, live_overlay

LIVE_ANALYSIS_HZ = 5.0  # at most, per camera: the overlays' rate (>= 4 Hz); the rest of two cores draws
BACKGROUND_NICE = 5  # the rig's and the analysis' threads yield the processor to the UI thread's
POSITIONS_S, MOTION_POSITIONS_S = 0.5, 0.2  # the positions beside the live frames, and while a sequence moves


def yield_to_the_ui_thread() -> None:
    """Lower the calling thread's scheduling priority (Linux: per thread; threads it starts inherit
    it), so drawing is not kept waiting behind computation on two shared cores; elsewhere a no-op."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), BACKGROUND_NICE)
    except (AttributeError, OSError):
        pass


def reduced_for_display(im: np.ndarray, dw: int, dh: int) -> np.ndarray:
    """``im`` reduced to fit ``dw`` x ``dh`` pixels, area-averaged: by a whole factor first (OpenCV's
    fast path, a few times cheaper than an area resize by any factor: the live view's main cost when
    idle), the rest (less than 2x) linearly.  The last rows and columns short of a whole block are
    dropped: under one displayed pixel."""
    h, w = im.shape[:2]
    f = min(1.0, max(0.1, min(dw / w, dh / h)))
    if f >= 0.999:
        return im
    k = int(1.0 / f)
    if k >= 2:
        im = cv2.resize(im[: h // k * k, : w // k * k], (w // k, h // k), interpolation=cv2.INTER_AREA)
    size = (max(1, round(w * f)), max(1, round(h * f)))
    if (im.shape[1], im.shape[0]) != size:
        im = cv2.resize(im, size, interpolation=cv2.INTER_LINEAR)
    return im


def on_screen_scale(im: np.ndarray, bits: int | None) -> np.ndarray:
    """A 16-bit frame as 8-bit grey levels for the screen, its full scale that of its camera's
    ``bits`` (a Mono12 frame holds 0..4095: shown on a 16-bit scale it would be near black)."""
    if im.dtype != np.uint16:
        return im
    shift = max(0, (bits or 16) - 8)
    return np.minimum(im >> shift, 255).astype(np.uint8)


class LiveFrames:
    """Mixed into the session (its station, signals and flags)."""

    def start_live_frames(self) -> None:
        self.live_analysis = False
        self.live_view = True  # False: the views hold what was put there (offline images)
        self._latest = None  # (images, pixel sizes) waiting for the analysis loop
        self._latest_lock = threading.Lock()
        self._analysis = None  # the live analysis loop in flight (a Future)
        self._live_error = ""  # the last live-analysis error said (not repeated at 5 Hz)
        self._at = {"positions": 0.0, "observed": 0.0, "analysis": 0.0}
        self.pool = ThreadPoolExecutor(max_workers=2, thread_name_prefix="fibrobot-analysis",
                                       initializer=yield_to_the_ui_thread)
        self.dispatch = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fibrobot-live",
                                           initializer=yield_to_the_ui_thread)
        self.display_px = (1226, 1028)  # (w, h) device pixels of the largest camera view, set by the window
        self.view_epoch = 0  # moved on by the window (UI thread); read where frames are grabbed
        self.view_why = "opened"

    def next_view(self, why: str) -> int:
        """What the views show changed (``why``): overlays computed before are not drawn from now on."""
        self.view_epoch += 1  # (one writer, the UI thread; an int read elsewhere is whole)
        self.view_why = why
        return self.view_epoch

    def view_key(self) -> ImageKey:
        return ImageKey("live" if self.live_view else "offline", self.view_epoch)

    # -- live frames and their analysis -----------------------------------------------------
    def _grab(self) -> None:
        st = self.station
        if st is None or self.busy:
            return
        try:
            if time.monotonic() - self._at["positions"] > POSITIONS_S:
                self._at["positions"] = time.monotonic()
                st.report_devices()
            if not self.live_view:  # offline images shown: the cameras wait
                return
            key = ImageKey("live", self.view_epoch)  # before the grab: a change during it drops these
            taken = st.grab_timed()
            if taken is None:  # a procedure is taking its frames: the views keep their last ones meanwhile
                return
            images, t_frame = taken
            self.show_frames(images, t_frame)
            if self.live_analysis:  # beside the acquisition, on the newest frames
                try:
                    sizes = pixel_sizes_um(st, [im.shape for im in images])  # the optics read on their thread
                except BadInputError as exc:
                    self._say_live_error(str(exc))
                    return
                with self._latest_lock:
                    self._latest = (images, sizes, key)
                if self._analysis is None or self._analysis.done():
                    self._analysis = self.dispatch.submit(self._analysis_loop)
        except FibrobotError as exc:
            self.error.emit(str(exc))

    def _say_live_error(self, text: str) -> None:
        if text and text != self._live_error:  # said once, not at the frame rate
            self.error.emit(f"live analysis: {text}")
        self._live_error = text

    def _analysis_loop(self) -> None:
        """The newest frames analysed, again as soon as newer ones are there (at most
        LIVE_ANALYSIS_HZ), until none are waiting or live analysis is switched off."""
        while self.live_analysis and self.live_view and not self.busy and self.station is not None:
            with self._latest_lock:
                latest, self._latest = self._latest, None
            if latest is None:
                return
            wait = self._at["analysis"] + 1.0 / LIVE_ANALYSIS_HZ - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            self._at["analysis"] = time.monotonic()
            try:
                self.analyze_views(*latest)
            except Exception as exc:  # noqa: BLE001 -- on a pool thread: said, never lost in a future
                self.error.emit(f"live analysis: {type(exc).__name__}: {exc}")
                return

    def analyze_views(self, images, sizes=None, key: ImageKey | None = None) -> None:
        t = time.perf_counter()
        out = analyze_views(self.station, images, self.pool, sizes=sizes, counting=self._want_counts)
        self._say_live_error("; ".join(f"camera {k + 1}: {a.error}" for k, a in enumerate(out) if a.error))
        if not self.live_view:  # offline images are shown now: these frames' overlays would cover them
            return
        overlays = [ViewOverlay(key=key) if a.result is None else live_overlay(a.result, key) for a in out]
        self.live_objects.emit([a.result for a in out], overlays, time.perf_counter() - t)
        if self._want_counts:
            self.live_counts.emit([a.stats for a in out])

    def show_frames(self, images, t_grab: float | None = None) -> None:
        """The frames reduced (area-averaged) to about the size the views show them at, so the UI thread
        draws a few hundred thousand pixels, not ten million (the views keep full-frame coordinates)."""
        bits = self.state.significant_bits if self.state is not None else ()
        out = [np.ascontiguousarray(on_screen_scale(reduced_for_display(im, *self.display_px),
                                                    bits[k] if k < len(bits) else None))
               for k, im in enumerate(images)]
        self.frames.emit(out, {"shape": images[0].shape[:2], "t_grab": time.monotonic() if t_grab is None else t_grab})

    def observe_motion(self, force: bool = False) -> None:
        """The positions reported, at most at 5 Hz (``force``: now): for a procedure that holds the worker
        (a calibration run, at each of its points and while it waits for its moves)."""
        self._observe_motion(force)

    def _observe_motion(self, force: bool = False) -> None:
        """While a sequence moves the axes (the worker is in it): the positions at 5 Hz and at every step."""
        now = time.monotonic()
        if self.station is not None and (force or now - self._at["observed"] >= MOTION_POSITIONS_S):
            self._at["observed"] = now
            try:
                self.positions.emit(self.station.positions())
            except FibrobotError:
                pass  # the sequence meets a lost device itself, and says so

    def analyze_files(self, paths, um_per_px: float | None = None) -> None:
        """Offline analysis of image files; the live view pauses while they are shown."""
        self.live_view = False
        key = ImageKey("offline", self.next_view(f"offline images {', '.join(str(p) for p in paths)}"))
        paths = [str(p) for p in paths]

        def run():
            with self._latest_lock:
                self._latest = None  # frames waiting for the live analysis: not drawn over these
            t = time.perf_counter()
            try:
                images, results = analyze_files(self.station, paths, self.pool, um_per_px)
            except FibrobotError as exc:
                raise FibrobotError(f"offline analysis: {exc}") from exc
            self.offline.emit(paths, images, results, [live_overlay(r, key) for r in results], time.perf_counter() - t)
        self.call(run, "analysing the images")
