"""Ctrl-C is the command line's STOP ALL.

The first Ctrl-C trips the station's stop (every axis stopped, the running
cycle ended at its next checkpoint in the safe state, each motion of it
said), the command then writes what was done and exits 130.  The stop is
sent from a thread of its own: the signal arrives on the main thread, which
may own the controller's line at that moment.  A second Ctrl-C interrupts at
once (Python's own KeyboardInterrupt).
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading

REASON = "Ctrl-C pressed"


@contextlib.contextmanager
def ctrl_c_stops(station):
    """While inside, Ctrl-C stops ``station`` instead of raising KeyboardInterrupt."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)

    def on_sigint(_signum, _frame):
        signal.signal(signal.SIGINT, signal.default_int_handler)  # a second Ctrl-C: at once
        print(f"\nfibrobot: {REASON}: stopping every axis; the cycle in progress ends in the safe state "
              "(Ctrl-C again to quit at once)", file=sys.stderr, flush=True)
        threading.Thread(target=station.stop_all, args=(REASON,), name="ctrl-c-stop", daemon=True).start()

    signal.signal(signal.SIGINT, on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
