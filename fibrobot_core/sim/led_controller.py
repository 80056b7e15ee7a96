"""A simulated four-channel LED driver speaking the line protocol of
Thorlabs' DC4100 as Micro-Manager's ThorlabsDCxxxx adapter uses it
(docs/hardware.md#lights): commands end in ``\\n`` (a ``\\r`` before it is
ignored), case does not matter, replies end in ``\\r\\n``; setting commands
answer nothing, errors are latched until ``e?`` reads them.

=================  ============================================================
``m <0|1|2>``      operating mode: constant current, brightness, external
``m?``             the mode
``bp <ch> <pct>``  channel ``ch`` (0..3)'s brightness, 0..100 % in 0.1 % steps
``bp? <ch>``       its brightness (``50.0``)
``o <ch> <0|1>``   the channel's LED off / on
``o? <ch>``        ``0`` or ``1``
``e?``             ``Error <code>: <text>`` (0: no error), and clears it
``n?``             the model (``DC4100``)
=================  ============================================================

What light a channel gives is the device's own state: off unless switched
on; in brightness mode its brightness; in constant-current mode (its state at
power-up, assumed, with the currents at 0) and external mode (nothing on the
modulation input) none.  The reply format of ``bp?`` and ``e?``, the error
codes and the power-up state are assumed from the adapter's parsing, not a
manual: check them against the DC4100's.  Faults for tests: ``silent`` (no
answer), ``garble`` (replies scrambled), ``drop_sets`` (setting commands lost
on the line).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

CHANNELS = 4
MODES = {0: "constant current", 1: "brightness", 2: "external"}
ERRORS = {0: "No error", 1: "Unknown command", 2: "Parameter out of range", 3: "Invalid channel"}


@dataclass
class LedFaults:
    silent: bool = False
    garble: bool = False
    drop_sets: bool = False


class _Refused(Exception):
    def __init__(self, code: int):
        self.code = code


class LedControllerSimulator:
    def __init__(self, clock=None, *, model: str = "DC4100"):
        self.clock = clock
        self.model = model
        self.mode = 0
        self.brightness = [0.0] * CHANNELS  # percent, 0.1 % steps
        self.lit = [False] * CHANNELS
        self.error = 0
        self.faults = LedFaults()
        self.received: list[str] = []
        self._lock = threading.Lock()

    def output_fraction(self, channel) -> float:
        """The share of its full light that channel ``channel``'s LED gives now (0 .. 1)."""
        try:
            ch = int(channel)
        except (TypeError, ValueError):
            return 0.0
        if not 0 <= ch < CHANNELS or not self.lit[ch] or self.mode != 1:
            return 0.0
        return self.brightness[ch] / 100.0

    def handle(self, line: bytes) -> bytes:
        """One command line (ending ``\\n``) in, the reply bytes out (b"" for none)."""
        text = line.decode("ascii", errors="replace").rstrip("\n").rstrip("\r").strip()
        with self._lock:
            self.received.append(text)
            if self.faults.silent:
                return b""
            query = text.split(" ", 1)[0].endswith("?")
            if self.faults.drop_sets and not query:
                return b""
            try:
                reply = self._execute(text.lower().split())
            except _Refused as exc:
                self.error = exc.code
                return b""
        if reply is None:
            return b""
        out = reply.encode("ascii")
        if self.faults.garble:
            out = bytes(reversed(out)) + b"\xfe"
        return out + b"\r\n"

    def _execute(self, words: list[str]) -> str | None:
        if not words:
            return None
        cmd, args = words[0], words[1:]
        if cmd == "e?":
            code, self.error = self.error, 0
            return f"Error {code}: {ERRORS[code]}"
        if cmd == "n?":
            return self.model
        if cmd == "m?":
            return str(self.mode)
        if cmd == "m":
            self.mode = int(self._number(args, 1, 0, (0, 2), whole=True))
            return None
        if cmd in ("bp", "bp?", "o", "o?"):
            ch = self._channel(args)
            if cmd == "bp?":
                return f"{self.brightness[ch]:.1f}"
            if cmd == "o?":
                return "1" if self.lit[ch] else "0"
            if cmd == "bp":
                self.brightness[ch] = round(self._number(args, 2, 1, (0.0, 100.0)), 1)
            else:
                self.lit[ch] = bool(self._number(args, 2, 1, (0, 1), whole=True))
            return None
        raise _Refused(1)

    def _channel(self, args: list[str]) -> int:
        if not args or not args[0].isdigit():
            raise _Refused(3)
        ch = int(args[0])
        if ch >= CHANNELS:
            raise _Refused(3)
        return ch

    @staticmethod
    def _number(args: list[str], count: int, index: int, span: tuple[float, float], *, whole: bool = False) -> float:
        if len(args) != count:
            raise _Refused(1)
        try:
            value = float(args[index])
        except ValueError:
            raise _Refused(2) from None
        if not span[0] <= value <= span[1] or (whole and not value.is_integer()):
            raise _Refused(2)
        return value
