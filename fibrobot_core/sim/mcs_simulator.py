"""A simulated SmarAct MCS controller unit that speaks the ASCII protocol.

It has its own strict parser (it does not share code with the driver's, so
the driver is tested against an independent reading of the protocol) and a
time-stepped motion model on a :mod:`clock <fibrobot_core.clock>`:
closed-loop moves run at the channel's speed (status 4, then 3 while holding
or 0), referencing drives to the reference mark (status 7) and makes the
position known, calibration takes a while (status 6), soft limits (SPL)
refuse targets with error 147.  Faults can be injected: latency, dropped
replies, garbled lines, error replies, a disconnect after N commands, and a
power cycle (positions read 0, physical position unknown).
"""

from __future__ import annotations

import random
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from fibrobot_core.sim import end_effector, force_sensor
from fibrobot_core.sim.command_log import DEFAULT_ENTRIES, CommandLog
from fibrobot_core.sim.end_effector import SimEndEffector
from fibrobot_core.sim.force_sensor import SimForceSensor

NO_SENSOR = 0  # GST sensor type codes: 1 = S (linear), 2 = SR (rotary); a channel without one answers error 129
LINEAR = 1
ROTARY = 2
END_EFFECTOR = -1  # in MOUNTED: an end-effector channel (a gripper driven by voltage), no GST code
FORCE_SENSOR = -2  # in MOUNTED: an end-effector channel with a force sensor (sim/force_sensor.py)
FULL_SPEED = {1: 2_000_000.0, 2: 30_000_000.0}  # "speed control off" (SCLS 0): 2 mm/s, 30 deg/s
TRAVEL_NM = 10_500_000  # an SLC-1730 travels 21 mm: +-10.5 mm about its centre
CALIBRATION_S = 2.0


@dataclass
class SimChannel:
    sensor: int = LINEAR
    phys: float = 0.0  # physical position, nm (rotary: micro-degrees)
    zero: float = 0.0  # phys value that reads 0
    referenced: bool = True
    mark: float = 1_234_567.0  # physical position of the reference mark
    speed: float = 0.0  # SCLS value; 0 = full speed
    limits: tuple[int, int] | None = None  # SPL, in read-out coordinates
    hold_ms: int = 0
    status: int = 0
    target: float = 0.0
    busy_until: float = 0.0  # calibration end
    pending_zero: bool = False
    t_last: float | None = None  # simulated time the motion was last advanced to
    safe_direction: int = 0  # SSD / GSD: 0 forward, 1 backward
    # something in the positioner's way: obstacle(from_phys, to_phys) -> the physical position (nm)
    # where a motion from ``from_phys`` towards ``to_phys`` is stopped by contact, or None (free).
    # A blocked closed-loop positioner stays there and keeps driving (status 4, never at target),
    # as a real stick-slip drive against a fiber or the glass does.  Set by the simulated rig's models.
    obstacle: Callable[[float, float], float | None] | None = field(default=None, repr=False)
    blocked: bool = False  # the last motion was stopped by the obstacle (the truth, off the wire)
    search: list[float] = field(default_factory=list, repr=False)  # FRM: the waypoints still ahead (phys)
    mark_at: float | None = None  # FRM: where the search meets the mark (phys; a rotary's next crossing)
    # an end effector instead of a positioner (a gripper driven by voltage; sim/end_effector.py):
    # ``phys`` is then its jaws' opening in nm, which no power cycle re-zeroes
    effector: SimEndEffector | None = field(default=None, repr=False)
    # a force sensor on an end-effector channel instead (sim/force_sensor.py): no position
    force: SimForceSensor | None = field(default=None, repr=False)

    def read(self) -> float:
        """What the controller reports (GP/GA): from where it was zeroed -- wherever it stood at power-up
        until the reference mark is found."""
        return self.phys - self.zero if self.effector is None else self.phys

    def truth(self) -> float:
        """Where it physically is, from its reference mark (the frame positions are read in once
        referenced): what the simulated rig's own models place the jaws, stages and glass by."""
        return self.phys - self.mark if self.effector is None else self.phys


@dataclass
class Faults:
    latency_s: float = 0.0
    drop_reply: float = 0.0  # probabilities per command
    garble: float = 0.0
    error_reply: float = 0.0
    disconnect_after: int | None = None  # commands: the line dead for good after this many
    disconnect_every: int | None = None  # commands: the line drops after every this many (a reopened one works)
    seed: int = 0


class SimDisconnected(Exception):
    """The simulated line went dead (fault injection)."""


_COMMAND = re.compile(r"^:([A-Z]+)(-?\d+(?:,-?\d+)*)?$")
_I32 = 2**31 - 1

# name -> (parameter count without the channel, has a channel first)
_SIGNATURES: dict[str, tuple[int, bool]] = {
    "SCM": (1, False), "GNC": (0, False), "GSI": (0, False), "GIV": (0, False), "GSE": (0, False),
    "SSE": (1, False), "R": (0, False), "CB": (1, False), "GCM": (0, False), "K": (1, False),
    "GST": (0, True), "GP": (0, True), "GA": (0, True), "GS": (0, True), "GPPK": (0, True),
    "GCLS": (0, True), "GPL": (0, True), "MPA": (2, True), "MPR": (2, True), "MAA": (3, True),
    "MAR": (3, True), "S": (0, True), "FRM": (3, True), "CS": (0, True), "SCLS": (1, True),
    "SPL": (2, True), "SP": (1, True), "GSD": (0, True), "SSD": (1, True), "GCT": (0, True),
    "MGOA": (2, True), "MGOR": (2, True), "GGO": (0, True),  # end effectors (sim/end_effector.py)
    "GF": (0, True), "SZF": (0, True),  # force sensors on end-effector channels (sim/force_sensor.py)
}


@dataclass
class McsSimulator:
    """One controller unit.  ``handle(line)`` takes a command line and returns
    the reply line (bytes, with LF) or None (a dropped reply)."""

    channels: list[SimChannel]
    clock: object
    faults: Faults = field(default_factory=Faults)
    baudrate: int = 115200
    log_entries: int = DEFAULT_ENTRIES  # each log keeps the newest this many (and counts them all)

    def __post_init__(self):
        self._lock = threading.RLock()  # re-entrant: settle callbacks may read other channels
        self._rng = random.Random(self.faults.seed)
        self._count = 0
        self.log = CommandLog(self.log_entries)  # (command, reply); reply None: dropped
        self.received = CommandLog(self.log_entries)  # each line received
        self.received_at = CommandLog(self.log_entries)  # wall time of each received line (latency measurements)
        # called as fn(command line) for every line received, with the lock held (a referee's watch)
        self.on_command: list = []
        # called as fn(channel index, read-out position) when a channel's move ends (the
        # simulated rig's handling model watches the grippers); called with the lock held
        self.on_settled: list = []
        self.keep_alive_ms = 0  # K: every positioner stopped when no command came for this long (0: off)
        self.keep_alive_trips = 0
        self._last_command_s: float | None = None

    def set_faults(self, faults: Faults) -> None:
        """Inject these faults from the next command on (their own random stream, counted from here)."""
        with self._lock:
            self.faults = faults
            self._rng = random.Random(faults.seed)
            self._count = 0

    # -- the wire ---------------------------------------------------------
    def handle(self, line: bytes) -> bytes | None:
        with self._lock:
            self._count += 1
            f = self.faults
            if f.disconnect_after is not None and self._count > f.disconnect_after:
                raise SimDisconnected("simulated disconnect")
            if f.disconnect_every and self._count % f.disconnect_every == 0:
                raise SimDisconnected(f"simulated disconnect (every {f.disconnect_every} commands)")
            if f.latency_s:
                self.clock.sleep(f.latency_s)
            self._keep_alive_check()
            self._last_command_s = self.clock.now()
            self.received.append(line)
            self.received_at.append(time.monotonic())
            for fn in self.on_command:
                fn(line)
            reply = self._reply(line.strip(b"\r\n"))
            if f.drop_reply and self._rng.random() < f.drop_reply:
                reply = None
            elif f.garble and self._rng.random() < f.garble:
                reply = b":P\x07#" + reply[3:]
            elif f.error_reply and self._rng.random() < f.error_reply:
                reply = b":E-1,150\n"
            self.log.append((line, reply))
            return reply

    def read_channel(self, channel: int) -> float:
        """The channel's true position now (nm or micro-degrees from its reference mark), off the wire:
        the simulator's truth, for the simulated rig's own models (the same as the read-out once
        referenced; before, the read-out counts from where the channel stood at power-up)."""
        with self._lock:
            self._keep_alive_check()
            ch = self.channels[channel]
            self._advance(ch)
            return ch.truth()

    def power_cycle(self) -> None:
        """Positions read 0 and are unknown until referenced again."""
        with self._lock:
            for ch in self.channels:
                self._advance(ch)
            self.power_cycle_unlocked()

    # -- the model ----------------------------------------------------------
    def _keep_alive_check(self) -> None:
        """The controller's watchdog: if the host has been silent for longer than ``K`` set, every
        positioner was stopped at that moment (motion advanced to it, then stopped)."""
        last, limit_s = self._last_command_s, self.keep_alive_ms / 1000.0
        if not limit_s or last is None or self.clock.now() - last <= limit_s:
            return
        fired = last + limit_s
        stopped = False
        for ch in self.channels:
            self._advance(ch, fired)
            if ch.status in (3, 4, 7):
                ch.status, ch.target, ch.search = 0, ch.phys, []
                stopped = True
        self.keep_alive_trips += stopped
        self._last_command_s = fired  # (once per silence)

    def _advance(self, ch: SimChannel, now: float | None = None) -> None:
        now = self.clock.now() if now is None else now
        dt = 0.0 if ch.t_last is None else max(0.0, now - ch.t_last)
        ch.t_last = now
        if ch.effector is not None:  # its jaws follow the voltage ramp
            if end_effector.advance(ch, dt, self._step_to):
                self._notify_settled(ch)
            return
        while ch.status in (4, 7):
            speed = ch.speed or FULL_SPEED[ch.sensor]
            gap = ch.target - ch.phys
            if abs(gap) > speed * dt:
                self._step_to(ch, ch.phys + (speed * dt if gap > 0 else -speed * dt))
                return
            dt -= abs(gap) / speed  # the time left after arriving (a search turns and goes on)
            if ch.target != ch.phys and self._step_to(ch, ch.target):
                return  # in contact: stays there, driving
            if ch.status == 7 and ch.search:
                ch.target = ch.search.pop(0)  # turned: the search goes on the other way
            elif ch.status == 7:
                found = ch.target == ch.mark_at  # else: an end stop, with abort on end stop
                ch.referenced = ch.referenced or found
                if found and ch.pending_zero:
                    ch.zero = ch.mark_at
                ch.status = 0
            else:
                ch.status = 3 if ch.hold_ms else 0
                self._notify_settled(ch)
        if ch.status == 6 and now >= ch.busy_until:
            ch.status = 0

    def _notify_settled(self, ch: SimChannel) -> None:
        index = next(i for i, c in enumerate(self.channels) if c is ch)
        for fn in self.on_settled:
            fn(index, ch.truth())

    @staticmethod
    def _step_to(ch: SimChannel, phys: float) -> bool:
        """Move the channel's physical position to ``phys`` unless an obstacle stops it first;
        True when it was stopped (it stays in contact, still driving)."""
        if phys == ch.phys:
            return ch.blocked  # no time passed: still where it was, in contact or not
        stop = ch.obstacle(ch.phys, phys) if ch.obstacle is not None else None
        if stop is None:
            ch.phys, ch.blocked = phys, False
            return False
        ch.phys, ch.blocked = float(stop), True
        return True

    def _reply(self, raw: bytes) -> bytes:
        try:
            text = raw.decode("ascii")
        except UnicodeDecodeError:
            return b":E-1,1\n"
        m = _COMMAND.match(text)
        if not m:
            return b":E-1,1\n"  # syntax error
        name = m.group(1)
        try:
            params = [int(v) for v in m.group(2).split(",")] if m.group(2) else []
        except ValueError:
            return b":E-1,4\n"
        if name not in _SIGNATURES:
            return b":E-1,2\n"  # invalid command
        n_params, has_channel = _SIGNATURES[name]
        if any(abs(p) > _I32 for p in params):
            return f":E{params[0] if has_channel and params else -1},3\n".encode()  # overflow
        if has_channel:
            if not params:
                return b":E-1,5\n"
            ch_index = params[0]
            if not 0 <= ch_index < len(self.channels):
                return f":E{ch_index},154\n".encode()  # invalid component
            args = params[1:]
            if len(args) < n_params:
                return f":E{ch_index},5\n".encode()
            if len(args) > n_params:
                return f":E{ch_index},6\n".encode()
            ch = self.channels[ch_index]
            self._advance(ch)
            return self._channel_command(name, ch_index, ch, args).encode() + b"\n"
        if len(params) < n_params:
            return b":E-1,5\n"
        if len(params) > n_params:
            return b":E-1,6\n"
        return self._system_command(name, params).encode() + b"\n"

    def _system_command(self, name: str, p: list[int]) -> str:
        if name == "SCM":
            return ":E-1,0" if p[0] == 0 else ":E-1,7"  # only synchronous mode is simulated
        if name == "GNC":
            return f":N{len(self.channels)}"
        if name == "GSI":
            return ":ID1234567"
        if name == "GIV":
            return ":IV1,5,0"
        if name == "GSE":
            return ":SE1"
        if name == "GCM":
            return ":CM0"  # synchronous: the only mode simulated (SCM)
        if name == "K":
            if p[0] < 0:
                return ":E-1,7"
            self.keep_alive_ms = p[0]
            return ":E-1,0"
        if name == "SSE":
            return ":E-1,0" if p[0] in (0, 1, 2) else ":E-1,7"
        if name == "CB":
            if p[0] not in (9600, 19200, 38400, 57600, 115200):
                return ":E-1,7"
            self.baudrate = p[0]
            return ":E-1,0"
        if name == "R":
            self.power_cycle_unlocked()
            return ":E-1,0"
        return ":E-1,2"

    def power_cycle_unlocked(self) -> None:
        for ch in self.channels:
            ch.zero, ch.referenced, ch.status, ch.target, ch.limits = ch.phys, False, 0, ch.phys, None
            ch.search = []
            if ch.force is not None:
                ch.force.power_cycle()

    def _channel_command(self, name: str, i: int, ch: SimChannel, a: list[int]) -> str:
        ack = f":E{i},0"
        rotary = ch.sensor == ROTARY
        if ch.force is not None or name in force_sensor.COMMANDS:
            return force_sensor.command(name, i, ch, a, self.clock.now())
        if ch.effector is not None or name in end_effector.COMMANDS:
            return end_effector.command(name, i, ch, a)
        if ch.sensor == NO_SENSOR and name in ("GST", "GP", "GA", "GPPK", "MPA", "MPR", "MAA", "MAR", "FRM", "CS"):
            return f":E{i},129"  # no sensor present
        if name == "GST":
            return f":ST{i},{ch.sensor}"
        if name == "GCT":
            return f":CT{i},0"  # every simulated channel is a positioner (0; 1: an end effector)
        if name == "GSD":
            return f":SD{i},{ch.safe_direction}"
        if name == "SSD":
            if a[0] not in (0, 1):
                return f":E{i},7"
            ch.safe_direction = a[0]
            return ack
        if name == "GP":
            return f":E{i},143" if rotary else f":P{i},{round(ch.read())}"
        if name == "GA":
            if not rotary:
                return f":E{i},143"
            total = round(ch.read())
            rev, angle = divmod(total, 360_000_000)
            return f":A{i},{angle},{rev}"
        if name == "GS":
            return f":S{i},{ch.status}"
        if name == "GPPK":
            return f":PPK{i},{int(ch.referenced)}"
        if name == "GCLS":
            return f":CLS{i},{round(ch.speed)}"
        if name == "GPL":
            lo, hi = ch.limits or (0, 0)
            return f":PL{i},{lo},{hi}"
        if name == "S":
            ch.status, ch.target, ch.search = 0, ch.phys, []
            return ack
        if name == "SCLS":
            if not 0 <= a[0] <= 100_000_000:
                return f":E{i},7"
            ch.speed = float(a[0])
            return ack
        if name == "SPL":
            if a[0] > a[1]:
                return f":E{i},7"
            ch.limits = (a[0], a[1])
            return ack
        if name == "SP":
            ch.zero = ch.phys - a[0]
            return ack
        if name == "CS":
            ch.status, ch.busy_until = 6, self.clock.now() + CALIBRATION_S
            return ack
        if name == "FRM":
            direction, hold, auto_zero = a
            if not 0 <= direction <= 7 or not 0 <= hold <= 60000 or auto_zero not in (0, 1):
                return f":E{i},7"
            ch.search, ch.mark_at = _reference_search(ch, direction)
            ch.status, ch.target, ch.hold_ms, ch.pending_zero = 7, ch.search.pop(0), hold, bool(auto_zero)
            return ack
        if name in ("MPA", "MPR"):
            if rotary:
                return f":E{i},143"
            value, hold = a
            if not 0 <= hold <= 60000:
                return f":E{i},7"
            target_read = value if name == "MPA" else ch.read() + value
            return self._start_move(i, ch, target_read, hold)
        if name in ("MAA", "MAR"):
            if not rotary:
                return f":E{i},143"
            angle, rev, hold = a
            if not 0 <= angle < 360_000_000 or not -32768 <= rev <= 32767 or not 0 <= hold <= 60000:
                return f":E{i},7"
            value = rev * 360_000_000 + angle
            target_read = value if name == "MAA" else ch.read() + value
            return self._start_move(i, ch, target_read, hold)
        return f":E{i},2"

    def _start_move(self, i: int, ch: SimChannel, target_read: float, hold: int) -> str:
        if ch.limits is not None and not ch.limits[0] <= target_read <= ch.limits[1]:
            return f":E{i},147"  # range limit reached
        target_phys = target_read + ch.zero
        if ch.sensor == LINEAR and abs(target_phys) > TRAVEL_NM:
            return f":E{i},142"  # end stop
        ch.status, ch.target, ch.hold_ms = 4, target_phys, hold
        ch.blocked = False  # a new target: reached at once if it is where the positioner stands in contact
        return f":E{i},0"


SEARCH_START_NM = 100_000.0  # FRM forward-backward: the first sweep's amplitude, doubled at each turn


def _reference_search(ch: SimChannel, direction: int) -> tuple[list[float], float | None]:
    """The waypoints (physical positions) of an FRM search from where the channel is: the model of how
    the controller looks for its reference mark (HARDWARE.md: 0 forward, 1 backward, 2 forward then
    backward, 3 backward then forward; 4-7 the same, aborting at an end stop).  One-way searches turn at
    an end stop; two-way searches sweep about the start with a doubling amplitude.  The search ends on
    the mark, or (abort) on the end stop where it gave up.  A rotary stage has no end stop: it turns
    to the mark's next crossing in the first direction.  Returns the waypoints and where the mark is
    met (None: the search gives up at an end stop)."""
    first = -1.0 if direction in (1, 3, 5, 7) else 1.0
    abort = direction >= 4
    if ch.sensor == ROTARY:
        turn = 360_000_000.0
        ahead = (first * (ch.mark - ch.phys)) % turn
        return [ch.phys + first * ahead], ch.phys + first * ahead
    ends = (-float(TRAVEL_NM), float(TRAVEL_NM))
    if direction in (0, 1, 4, 5):
        legs = [ends[1] if first > 0 else ends[0], ends[0] if first > 0 else ends[1]]
    else:
        legs, amplitude = [], SEARCH_START_NM
        while amplitude < 4 * TRAVEL_NM:
            legs += [ch.phys + first * amplitude, ch.phys - first * amplitude]
            amplitude *= 2
    out, at = [], ch.phys
    for leg in legs:
        leg = min(max(leg, ends[0]), ends[1])
        if min(at, leg) <= ch.mark <= max(at, leg):
            return [*out, ch.mark], ch.mark
        if leg in ends and abort:
            return [*out, leg], None
        out.append(leg)
        at = leg
    return [*out, ch.mark], ch.mark


#: What is mounted on the default rig's controller units: each channel's positioner, by its
#: sensor type.  The simulator's own knowledge of the hardware (it answers GST from it), never
#: taken from a rig profile: a profile that calls a channel something else is caught at connection.
MOUNTED: dict[int, tuple[int, ...]] = {
    0: (LINEAR,) * 9,  # manipulators N (channels 0-2: x, y, z), S (3-5), W (6-8): SLC-1730 linear stages
    # grippers N, S, W (0-2), XY stage x, y (3, 4), rotary stage (5), force sensors on W and S (end effectors 6, 7)
    1: (LINEAR,) * 5 + (ROTARY,) + (FORCE_SENSOR,) * 2,
    # Fibrobot I's: SG-06-EX grippers N, S, W driven by voltage (end effectors 0-2), XY stage, rotary stage,
    # force sensors on W and S (end effectors 6, 7)
    2: (END_EFFECTOR,) * 3 + (LINEAR, LINEAR, ROTARY) + (FORCE_SENSOR,) * 2,
}


#: Where each channel of the default rig stands at power-up (nm or micro-degrees from its reference
#: mark, which lies at the middle of the travel): where the last session left it.  The Z axes stand
#: above their marks (the tips raised), so that referencing them "up first" is what the rig needs.
POWER_UP: dict[int, tuple[float, ...]] = {
    0: (240_000.0, -180_000.0, 320_000.0, -150_000.0, 210_000.0, 280_000.0, 130_000.0, -260_000.0, 350_000.0),
    1: (200_000.0, 250_000.0, 180_000.0, -400_000.0, 300_000.0, 12_000_000.0, 0.0, 0.0),
    2: (0.0, 0.0, 0.0, -400_000.0, 300_000.0, 12_000_000.0, 0.0, 0.0),  # (end effectors: no position to know)
}


def default_unit(unit: int, clock, *, referenced: bool = False) -> McsSimulator:
    """A controller unit of the default simulated rig (Fibrobot II), its channels as :data:`MOUNTED` says,
    powered up as a real MCS is: unreferenced, each position read as 0 where the channel stands
    (:data:`POWER_UP`), until ``FRM`` finds the reference mark (the middle of the travel: read 0 there
    after referencing).  ``referenced``: already referenced, standing on the marks (protocol tests).

    Unit 0: manipulators N (channels 0-2: x, y, z), S (3-5), W (6-8).
    Unit 1: grippers N, S, W (0-2), XY stage x, y (3, 4), rotary stage (5), force sensors (6, 7: W, S).
    Unit 2 (Fibrobot I's): SG-06-EX grippers N, S, W on end-effector channels (0-2), the stages and force
    sensors as unit 1.
    """
    if unit not in MOUNTED:
        raise ValueError(f"the default rig has controller units {', '.join(map(str, MOUNTED))}, not {unit}")
    channels = []
    for k, (sensor, start) in enumerate(zip(MOUNTED[unit], POWER_UP[unit])):
        if sensor == FORCE_SENSOR:
            channels.append(SimChannel(sensor=NO_SENSOR, referenced=False,
                                       force=SimForceSensor(seed=100 * unit + k, t0_s=clock.now())))
            continue
        if sensor == END_EFFECTOR:
            channels.append(_end_effector_channel())
            continue
        phys = 0.0 if referenced else start
        channels.append(SimChannel(sensor=sensor, mark=0.0, phys=phys, zero=phys, referenced=referenced))
    return McsSimulator(channels=channels, clock=clock)


def _end_effector_channel() -> SimChannel:
    """An SG-06-EX at rest on its end-effector channel: no voltage, the jaws open."""
    effector = SimEndEffector()
    return SimChannel(sensor=NO_SENSOR, phys=effector.opening_nm(), referenced=False, effector=effector)
