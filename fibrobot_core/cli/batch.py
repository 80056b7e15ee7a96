"""The images of ``fibrobot analyze`` (one view) analysed one by one or in
``--jobs N`` processes, with the same output either way, and the progress
line on a terminal.

Each image is analysed by :func:`analyse_one`, in this process or in a
worker; the worker hands back the JSON entry and the lines to print, and
this process prints them and collects the entries in the order the images
were given, so the JSON and the warnings are identical to a serial run's.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any, TextIO

from fibrobot_core.analysis.image import analyze_image
from fibrobot_core.analysis.overlay import write_overlay
from fibrobot_core.cli.common import one_line_error
from fibrobot_core.files import json_text
from fibrobot_core.vision.bit_depth import file_significant_bits
from fibrobot_core.vision.frames import as_grey_frame, read_image

MAX_JOBS = 64
QUEUED_PER_WORKER = 3


def parse_jobs(text: str) -> tuple[int | None, str | None]:
    """``--jobs`` as a number of processes (0: one per core), or why it cannot be."""
    try:
        value = int(text)
    except ValueError:
        return None, f"--jobs takes a whole number of processes from 1 to {MAX_JOBS} (0: one per core), got {text!r}"
    if not 0 <= value <= MAX_JOBS:
        return None, f"--jobs takes a whole number of processes from 1 to {MAX_JOBS} (0: one per core), got {text!r}"
    return (value or cores()), None


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class ImageJob:
    """One image to analyse; ``overlay`` the PNG to write, if any."""

    name: str
    um_per_px: float
    mode: str
    overlay: str | None = None


@dataclass
class ImageOutcome:
    """The JSON entry of one image as text (:func:`entry_text`: made where
    the image was analysed, so a worker does that work too), and what to
    print for it, in order: ("warning" | "error", message)."""

    text: str
    messages: list[tuple[str, str]] = field(default_factory=list)


def entry_text(entry: dict[str, Any]) -> str:
    """An image's entry as it stands in the document's ``images`` list, two
    levels in: exactly what ``json_text(document, indent=1)`` writes there
    (JSON text has no raw newline inside a string, so every newline is
    structure)."""
    return json_text(entry, indent=1, allow_nan=False).replace("\n", "\n  ")


def document_text(schema_version: int, entries: list[str]) -> str:
    """``json_text({"schema_version": ..., "images": [...]}, indent=1)`` from the entries' texts."""
    if not entries:
        return f'{{\n "schema_version": {schema_version},\n "images": []\n}}'
    return (f'{{\n "schema_version": {schema_version},\n "images": [\n  ' + ",\n  ".join(entries)
            + "\n ]\n}")


_PARAMS: Any = None  # a worker's vision parameters, set once by _start_worker


def analyse_one(job: ImageJob, params: Any = None) -> ImageOutcome:
    """Read, analyse and (with ``job.overlay``) draw one image; never raises
    for a bad image (its entry carries the error)."""
    params = _PARAMS if params is None else params
    name = job.name
    entry: dict[str, Any] = {"path": name, "um_per_px": job.um_per_px, "mode": job.mode, "error": None,
                             "warnings": [], "objects": []}
    messages: list[tuple[str, str]] = []
    try:
        raw = read_image(name)
        frame, warnings = as_grey_frame(raw, name=name)
        result = analyze_image(frame, um_per_px=job.um_per_px, params=params, mode=job.mode, name=name,
                               significant_bits=file_significant_bits(name))
        result.path = name
        result.warnings = warnings + result.warnings
        entry = result.to_dict()
        messages += [("warning", w) for w in result.warnings]
        if job.overlay is not None:
            write_overlay(job.overlay, frame, result)
            entry["overlay"] = job.overlay
    except Exception as exc:  # noqa: BLE001 - one bad image must not end the batch
        entry["error"] = one_line_error(name, exc)
        messages.append(("error", entry["error"]))
    try:
        text = entry_text(entry)
    except ValueError as exc:  # a value JSON cannot hold (not a number): say so, keep the batch
        error = f"{name}: the results cannot be written as JSON ({exc})"
        text = entry_text({"path": name, "um_per_px": job.um_per_px, "mode": job.mode, "error": error,
                           "warnings": [], "objects": []})
        messages.append(("error", error))
    return ImageOutcome(text, messages)


def _start_worker(params: Any) -> None:
    """A worker: one core each (OpenCV's own threads would only compete),
    Ctrl-C left to the parent, which ends the batch."""
    global _PARAMS
    _PARAMS = params
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import cv2

    cv2.setNumThreads(1)


def analyse_all(jobs: list[ImageJob], params: Any, n_processes: int) -> Iterator[ImageOutcome]:
    """The outcome of each job, in the jobs' order.  With ``n_processes`` > 1
    (and more than one job) this process and ``n_processes - 1`` workers
    share the images: this one starts at once while the workers start up, and
    takes the next image whenever it is free."""
    n_processes = min(n_processes, len(jobs))
    if n_processes <= 1:
        for job in jobs:
            yield analyse_one(job, params)
        return
    import cv2

    n_workers = n_processes - 1
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # one core for this process too, like each worker
    pool = ProcessPoolExecutor(max_workers=n_workers, mp_context=_context(), initializer=_start_worker,
                               initargs=(params,))
    # the workers start on another thread (their server imports the analysis
    # first, a second or so), while this one gets on with the first images
    ready = threading.Event()
    starter = threading.Thread(target=_start_workers, args=(pool, n_workers, ready), daemon=True,
                               name="fibrobot-jobs-start")
    starter.start()
    try:
        queue: dict[int, Future] = {}  # the images given to the workers, until collected here
        done: dict[int, ImageOutcome] = {}  # finished, waiting for their turn to be handed on
        following = 0
        taken = 0
        while following < len(jobs):
            _collect(queue, [f for f in queue.values() if f.done()], done)
            # enough images ahead of each worker that it never waits while this process analyses one
            while ready.is_set() and len(queue) < QUEUED_PER_WORKER * n_workers and taken < len(jobs):
                queue[taken] = pool.submit(analyse_one, jobs[taken])
                taken += 1
            while following in done:
                yield done.pop(following)
                following += 1
            if following >= len(jobs):
                break
            if taken < len(jobs):
                done[taken] = analyse_one(jobs[taken], params)
                taken += 1
            elif (k := _take_back(queue)) is not None:  # the last images: not left waiting for a worker
                done[k] = analyse_one(jobs[k], params)
            elif following not in done:
                finished, _ = wait(queue.values(), return_when=FIRST_COMPLETED)
                _collect(queue, finished, done)
    finally:
        starter.join()
        pool.shutdown(wait=True, cancel_futures=True)
        cv2.setNumThreads(threads)


def _start_workers(pool: ProcessPoolExecutor, n_workers: int, ready: threading.Event) -> None:
    """Start every worker (one task each, which returns once it runs), then
    say the pool is ready; a pool that cannot start says so at the first
    image given to it."""
    try:
        for future in [pool.submit(_started) for _ in range(n_workers)]:
            future.result()
    except Exception:  # noqa: BLE001, S110 - the images given to the pool will raise it where it is handled
        pass
    finally:
        ready.set()


def _started() -> bool:
    return True


def _context():
    """Workers forked from a fresh server process that has imported the
    analysis (so each starts at once), never from this process: forking a
    process whose OpenCV threads may hold a lock deadlocks the child.  Spawned
    where there is no fork (Windows)."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["fibrobot_core.cli.batch", "fibrobot_core.analysis.image",
                                        "fibrobot_core.analysis.overlay", "fibrobot_core.vision.frames"])
        return context
    return multiprocessing.get_context("spawn")


def _take_back(queue: dict[int, Future]) -> int | None:
    """The last image still waiting for a worker, taken off its queue."""
    for k in sorted(queue, reverse=True):
        if queue[k].cancel():
            del queue[k]
            return k
    return None


def _collect(queue: dict[int, Future], finished, done: dict[int, ImageOutcome]) -> None:
    for k in [k for k, f in queue.items() if f in finished]:
        done[k] = queue.pop(k).result()


class Progress:
    """``analysed 37/100 images (2.1 per s)`` on standard error, redrawn in
    place, when it is a terminal (never in a log or a pipe) and there is more
    than one image.  ``say`` prints a line above it."""

    def __init__(self, total: int, stream: TextIO | None = None, clock: Callable[[], float] = time.monotonic):
        self.stream = sys.stderr if stream is None else stream
        self.total = total
        self.enabled = total > 1 and bool(getattr(self.stream, "isatty", lambda: False)())
        self.clock = clock
        self.start = clock()
        self.done = 0
        self.shown = False

    def step(self) -> None:
        self.done += 1
        if self.enabled:
            elapsed = self.clock() - self.start
            rate = f" ({self.done / elapsed:.1f} per s)" if elapsed > 0 else ""
            self.stream.write(f"\r\x1b[Kanalysed {self.done}/{self.total} images{rate}")
            self.stream.flush()
            self.shown = True

    def say(self, print_line: Callable[[str], None], message: str) -> None:
        self.clear()
        print_line(message)

    def clear(self) -> None:
        if self.shown:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self.shown = False

    def finish(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
            self.shown = False
