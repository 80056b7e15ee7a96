"""A simulated controller unit behind the real driver, for the hardware tests."""

from __future__ import annotations

import contextlib
import itertools

from fibrobot_core.clock import VirtualClock
from fibrobot_core.hardware.mcs import McsController
from fibrobot_core.hardware.transport import LineTransport
from fibrobot_core.sim.mcs_simulator import default_unit
from fibrobot_core.sim.protocol_mcssim import register, unregister

_names = itertools.count()


@contextlib.contextmanager
def simulated_unit(unit: int = 0, *, timeout_s: float = 0.05, options: str = "", connect: bool = True,
                   referenced: bool = True):
    """(clock, simulator, driver) for a unit of the default rig on an in-process
    ``mcssim://`` line (``options``: the URL's query, e.g. ``"?baud=9600"``); ``referenced``: the
    unit's reference marks already found (False: as powered up)."""
    clock = VirtualClock()
    sim = default_unit(unit, clock, referenced=referenced)
    name = f"test-unit-{next(_names)}"
    ctl = McsController(LineTransport(register(name, sim) + options, timeout_s=timeout_s))
    try:
        if connect:
            ctl.connect()
        yield clock, sim, ctl
    finally:
        ctl.transport.close()
        unregister(name)
