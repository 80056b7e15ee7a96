"""Driver of a SmarAct MCS controller unit over its ASCII protocol.

Synchronous mode: every command gets exactly one reply line.  Replies are
parsed by the command sent (:mod:`mcs_protocol`).  Error policy (HARDWARE.md
section 6, widened): queries, absolute moves and stops are retried up to
``RETRIES`` times after a resync (HARDWARE.md says twice; they are idempotent,
so asking again cannot move a stage twice, and a line that loses one reply in
twenty would otherwise fault a cycle in three) -- also after the controller's transient error replies (150 "command
not processable", 153 "command queue full"), and once over a reopened line
when the line was lost (the startup redone; a channel that lost its reference
meanwhile stops it there); relative moves are never retried (a lost reply
would otherwise move the stage twice) -- after a failed relative move the
caller re-reads the position.  What was met on the way is kept in
``incidents`` (bounded), so that a fault soak can name every one.
Positions here are in the controller's units (nm, micro-degrees);
:mod:`fibrobot_core.hardware.axes` converts to µm and degrees.
"""

from __future__ import annotations

import collections
import math
import threading
import time
from dataclasses import dataclass

from fibrobot_core.errors import (
    CommTimeout,
    ControllerError,
    DeviceError,
    Disconnected,
    LimitError,
    NotReferenced,
    ProtocolError,
)
from fibrobot_core.hardware import mcs_protocol as proto
from fibrobot_core.hardware.mcs_protocol import format_command
from fibrobot_core.hardware.transport import LineTransport

RETRIES = 4  # queries, absolute moves and stops are idempotent: asking again cannot move anything twice
NO_SENSOR = 129
TRANSIENT_ERRORS = frozenset({150, 153})  # the controller was busy: the same command may be sent again
INCIDENTS_KEPT = 1000
MAX_SPEED = 100_000_000  # SCLS: nm/s (micro-degrees/s), HARDWARE.md section 1


@dataclass(frozen=True)
class ChannelState:
    channel: int
    status: int
    position: int  # nm, or micro-degrees for a rotary channel

    @property
    def moving(self) -> bool:
        return self.status in proto.MOVING_STATUS


class McsController:
    def __init__(self, transport: LineTransport, *, keep_alive_ms: int = 0):
        self.transport = transport
        self.keep_alive_ms = int(keep_alive_ms)  # K sent at connection (0: the watchdog off)
        self.n_channels = 0
        self.sensor_types: dict[int, int | None] = {}
        self.referenced: dict[int, bool] = {}
        self.end_effectors: set[int] = set()  # channels that GCT reports as end effectors (no sensor)
        self.incidents: collections.deque = collections.deque(maxlen=INCIDENTS_KEPT)  # (wall time, what)
        self.counts: collections.Counter = collections.Counter()  # incidents by kind, never cut
        self._stop_count = 0  # stop_all() calls
        self._channel_stops: collections.Counter = collections.Counter()
        self._stops_lock = threading.Lock()
        self._reconnecting_on: int | None = None  # the thread redoing the startup (its own queries do not reopen)
        self._reopen_lock = threading.RLock()  # one reopening at a time, whichever thread meets the lost line
        # called before every motion command is sent; raises to refuse it (the rig's stop latch)
        self.guard = None
        self._speeds: dict[int, int] = {}  # the speeds sent (sent again over a reopened line)

    # -- startup -------------------------------------------------------------
    def connect(self) -> None:
        """Drain junk, select synchronous mode, set the keep-alive watchdog, read channels, sensors,
        referencing."""
        self.transport.drain()
        self._command("SCM", None, 0)
        if self.keep_alive_ms:
            self._command("K", None, self.keep_alive_ms)
        (self.n_channels,) = self._query("GNC", None)
        for ch in range(self.n_channels):
            try:
                (self.sensor_types[ch],) = self._query("GST", ch, ch)
            except ControllerError as exc:
                if self._end_effector(ch):  # a gripper driven by voltage: no sensor, no reference
                    self.end_effectors.add(ch)
                elif exc.code != NO_SENSOR:
                    raise
                self.sensor_types[ch] = None
                continue
            (ppk,) = self._query("GPPK", ch, ch)
            self.referenced[ch] = bool(ppk)

    def _end_effector(self, channel: int) -> bool:
        """Whether GCT says the channel is an end effector (a controller that does not know GCT: no)."""
        try:
            (kind,) = self._query("GCT", channel, channel)
        except ControllerError:
            return False
        return kind == proto.END_EFFECTOR_CHANNEL

    def reconnect(self) -> list[int]:
        """Reopen the line and redo the startup; returns the channels that were
        referenced before and are not now (the controller was power cycled:
        they must be referenced again before any absolute move)."""
        with self._reopen_lock:
            return self._reconnect()

    def _reconnect(self) -> list[int]:
        was = {ch for ch, ok in self.referenced.items() if ok}
        url, baud, timeout = self.transport.url, self.transport.baudrate, self.transport.timeout_s
        self.transport.close()
        self.transport = LineTransport(url, baudrate=baud, timeout_s=timeout)
        self.connect()
        return sorted(ch for ch in was if not self.referenced.get(ch, False))

    def stops(self, channel: int) -> int:
        """How many stops this channel has been sent (its own and every stop_all): a move that sees
        the number change was stopped."""
        with self._stops_lock:
            return self._stop_count + self._channel_stops[channel]

    def _incident(self, kind: str, what: str) -> None:
        self.counts[kind] += 1
        self.incidents.append((time.time(), what))

    def beat(self) -> bool:
        """The keep-alive heartbeat: a harmless query when the line is idle; False when it was busy
        (then it is not silent either)."""
        line = self.transport.query_if_idle(format_command("GNC"))
        if line is None:
            return False
        proto.parse_query(line, "GNC", None)
        return True

    def release_keep_alive(self) -> None:
        """``K0``: the watchdog off, for a host that closes the line on purpose."""
        if self.keep_alive_ms:
            self._command("K", None, 0)

    def is_rotary(self, channel: int) -> bool:
        return proto.sensor_kind(self.sensor_types.get(channel)) == "rotary"

    # -- queries -------------------------------------------------------------
    def position(self, channel: int) -> int:
        if self.is_rotary(channel):
            angle, rev = self._query("GA", channel, channel)
            return rev * 360_000_000 + angle
        (pos,) = self._query("GP", channel, channel)
        return pos

    def status(self, channel: int) -> int:
        (code,) = self._query("GS", channel, channel)
        return code

    def is_referenced(self, channel: int) -> bool:
        (ppk,) = self._query("GPPK", channel, channel)
        self.referenced[channel] = bool(ppk)
        return bool(ppk)

    def poll(self, channels: list[int]) -> list[ChannelState]:
        """Status and position of several channels in one pipelined exchange."""
        commands, parsers = [], []
        for ch in channels:
            commands.append(format_command("GS", ch))
            parsers.append(("GS", ch))
            if self.is_rotary(ch):
                commands.append(format_command("GA", ch))
                parsers.append(("GA", ch))
            else:
                commands.append(format_command("GP", ch))
                parsers.append(("GP", ch))
        replies = self._retrying(lambda: self.transport.query_many(commands))
        values = [proto.parse_query(line, cmd, ch) for line, (cmd, ch) in zip(replies, parsers)]
        out = []
        for k, ch in enumerate(channels):
            (status,) = values[2 * k]
            pos = values[2 * k + 1]
            position = pos[1] * 360_000_000 + pos[0] if len(pos) == 2 else pos[0]
            out.append(ChannelState(ch, status, position))
        return out

    # -- motion --------------------------------------------------------------
    def _may_move(self) -> None:
        if self.guard is not None:
            self.guard()

    def move_absolute(self, channel: int, target: int, hold_ms: int = 60000) -> None:
        self._may_move()
        if self.is_rotary(channel):
            rev, angle = divmod(int(target), 360_000_000)
            self._command("MAA", channel, channel, angle, rev, hold_ms)
        else:
            self._command("MPA", channel, channel, int(target), hold_ms)

    def move_relative(self, channel: int, delta: int, hold_ms: int = 60000) -> None:
        """Never retried: a lost acknowledgement must not move the stage twice."""
        self._may_move()
        if self.is_rotary(channel):
            rev, angle = divmod(int(delta), 360_000_000)
            self._command("MAR", channel, channel, angle, rev, hold_ms, retry=False)
        else:
            self._command("MPR", channel, channel, int(delta), hold_ms, retry=False)

    def stop(self, channel: int) -> None:
        with self._stops_lock:
            self._channel_stops[channel] += 1
        cmd = format_command("S", channel)
        self._retrying(lambda: proto.check_ack(self.transport.query(cmd, urgent=True), "S", channel))

    def stop_all(self) -> list[Exception]:
        """Stop every channel: one pipelined write of ``S`` commands that goes
        ahead of anything waiting for the line.  Returns the channels' errors
        (a stop is attempted on every channel whatever the others answer)."""
        with self._stops_lock:
            self._stop_count += 1
        channels = list(range(self.n_channels))
        errors: list[Exception] = []
        for attempt in range(RETRIES + 1):
            commands = [format_command("S", ch) for ch in channels]
            used = self.transport
            try:
                replies = used.query_many(commands, urgent=True)
            except (CommTimeout, ProtocolError) as exc:
                self._incident("retried", f"stop: {exc}; sent again")
                self.transport.drain()
                continue
            except Disconnected as exc:
                if attempt == RETRIES or self._reconnecting_here():
                    raise
                self._reopen(exc, used)
                continue
            again, errors = [], []
            for ch, line in zip(channels, replies):
                try:
                    proto.check_ack(line, "S", ch)
                except ControllerError as exc:
                    (again if exc.code in TRANSIENT_ERRORS else errors).append(ch if exc.code in TRANSIENT_ERRORS
                                                                              else exc)
                except ProtocolError:
                    again.append(ch)
            if not again:
                return errors
            channels = again
            self._incident("retried", f"stop of channels {again}: no clear acknowledgement; sent again")
        return errors + [DeviceError(f"channel {ch}: the stop was not acknowledged") for ch in channels]

    # -- end effectors (grippers driven by voltage: hardware/grippers.py) ------------------------
    def gripper_opening(self, channel: int) -> int:
        """GGO: the opening value the end effector applies (1/100 V)."""
        (value,) = self._query("GGO", channel, channel)
        return value

    def move_gripper_opening(self, channel: int, value: int, speed: int) -> None:
        """MGOA: ramp to the opening ``value`` (1/100 V) at ``speed`` (1/100 V/s); absolute, so retried."""
        self._may_move()
        self._command("MGOA", channel, channel, int(value), int(speed))

    def move_gripper_opening_relative(self, channel: int, diff: int, speed: int) -> None:
        """MGOR: never retried (a lost acknowledgement must not move the jaws twice)."""
        self._may_move()
        self._command("MGOR", channel, channel, int(diff), int(speed), retry=False)

    # -- force sensors on end-effector channels (hardware/force_mcs.py) -----------------------------
    def force(self, channel: int) -> int:
        """GF: the force the channel's sensor measures, in the controller's unit (1/10 µN: ALBA's client,
        unconfirmed); the value after the last comma.  A query: retried."""
        values = self._query("GF", channel, channel)
        if not values:
            raise ProtocolError(f"channel {channel}: 'GF' got a reply without a value")
        return values[-1]

    def zero_force(self, channel: int) -> None:
        """SZF: the force measured now reads 0 (tare); idempotent, so retried."""
        self._command("SZF", channel, channel)

    def find_reference(self, channel: int, direction: int = 0, hold_ms: int = 60000, auto_zero: bool = True) -> None:
        self._may_move()
        self._command("FRM", channel, channel, direction, hold_ms, int(auto_zero))

    def set_speed(self, channel: int, speed: float) -> None:
        """The closed-loop speed, nm/s (micro-degrees/s rotary), from 1 to 1e8.  ``SCLS<ch>,0``
        switches speed control off -- full speed -- so a speed that would be sent as 0
        (below 1) is refused, never rounded down to it; so is one the controller cannot take."""
        if not (math.isfinite(speed) and speed >= 1 - 1e-9 and round(speed) <= MAX_SPEED):
            raise LimitError(f"channel {channel}: speed {speed:g} nm/s cannot be sent: the MCS takes whole nm/s "
                             f"(micro-degrees/s) from 1 .. {MAX_SPEED}, and 0 would switch its speed control off "
                             "(full speed)")
        self._command("SCLS", channel, channel, max(1, round(speed)))
        self._speeds[channel] = max(1, round(speed))

    def set_limits(self, channel: int, low: int, high: int) -> None:
        self._command("SPL", channel, channel, int(low), int(high))

    # -- plumbing ------------------------------------------------------------
    def _retrying(self, exchange):
        failures, reopened = 0, False
        while True:
            line = self.transport
            try:
                return exchange()
            except (CommTimeout, ProtocolError) as exc:
                failures += 1
                if failures > RETRIES:
                    raise
                self._incident("retried", f"{exc}; asked again")
                self.transport.drain()  # resync: throw away a late or garbled reply
            except ControllerError as exc:
                failures += 1
                if exc.code not in TRANSIENT_ERRORS or failures > RETRIES:
                    raise
                self._incident("retried", f"{exc}; asked again")
            except Disconnected as exc:
                if reopened or self._reconnecting_here():
                    raise
                reopened = True
                self._reopen(exc, line)

    def _reconnecting_here(self) -> bool:
        return self._reconnecting_on == threading.get_ident()

    def _reopen(self, exc: Exception, line=None) -> None:
        """The line was lost: reopen it and redo the startup once; positions known again.  A channel
        that lost its reference meanwhile (the controller was power cycled) is not moved blind.
        ``line``: the transport that failed (another thread may have reopened it meanwhile)."""
        with self._reopen_lock:
            if line is not None and self.transport is not line:
                return  # reopened by another thread while this one waited
            self._reopen_locked(exc)

    def _reopen_locked(self, exc: Exception) -> None:
        self._reconnecting_on = threading.get_ident()
        try:
            lost = self._reconnect()
        except DeviceError as again:
            self._incident("lost", f"line lost ({exc}); reopening failed: {again}")
            raise Disconnected(f"{self.transport.url}: connection lost ({exc}) and could not be reopened "
                               f"({again}): check the cable and that the controller is powered") from again
        finally:
            self._reconnecting_on = None
        self._incident("reconnected", f"line lost ({exc}); reopened")
        for channel, speed in list(self._speeds.items()):  # (a controller that restarted forgot them)
            self._command("SCLS", channel, channel, speed)
        if lost:
            raise NotReferenced(f"{self.transport.url}: the controller lost the reference of channels {lost} "
                                "(power cycled?): find the reference marks again before moving")

    def _query(self, name: str, channel: int | None, *params: int) -> tuple[int, ...]:
        cmd = format_command(name, *params)
        return self._retrying(lambda: proto.parse_query(self.transport.query(cmd), name, channel))

    def _command(self, name: str, channel: int | None, *params: int, retry: bool = True) -> None:
        cmd = format_command(name, *params)
        if not retry:
            proto.check_ack(self.transport.query(cmd), name, channel)
            return
        self._retrying(lambda: proto.check_ack(self.transport.query(cmd), name, channel))
