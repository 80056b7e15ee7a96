"""A referee on the simulated lines: every absolute move the software sends, checked against the rig
profile's soft limits (the fault soak's "0 commands outside limits").

It reads the wire as the controller does (``:MPA<ch>,<nm>,<hold>``, ``:MAA<ch>,<µdeg>,<rev>,<hold>``),
independently of the driver's own checks, and only counts: the simulated controller still obeys.
"""

from __future__ import annotations

import re
import threading

_MOVE = re.compile(rb"^:(MPA|MAA)(\d+),(-?\d+),(-?\d+)")
NM_PER_UM, UDEG_PER_DEG = 1000.0, 1_000_000.0


class LimitWatch:
    def __init__(self):
        self._axes: dict[tuple[str, int], tuple[str, float, float, int, float]] = {}
        self._lock = threading.Lock()
        self.moves = 0
        self.outside: list[str] = []  # the first offending commands, one line each (bounded)
        self.outside_count = 0

    def watch(self, unit_name: str, unit, axes) -> None:
        """``axes``: the profile's AxisSpecs on ``unit`` (name, channel, kind, direction, limits)."""
        for a in axes:
            scale = UDEG_PER_DEG if a.kind == "rotary" else NM_PER_UM
            self._axes[(unit_name, a.channel)] = (a.name, a.limits[0], a.limits[1], a.direction, scale)
        unit.on_command.append(lambda line, name=unit_name: self._seen(name, line))

    def _seen(self, unit_name: str, line: bytes) -> None:
        m = _MOVE.match(line.strip())
        if m is None:
            return
        kind, ch = m.group(1), int(m.group(2))
        spec = self._axes.get((unit_name, ch))
        if spec is None:
            return
        name, low, high, direction, scale = spec
        raw = int(m.group(3)) + (int(m.group(4)) * 360_000_000 if kind == b"MAA" else 0)
        target = direction * raw / scale
        with self._lock:
            self.moves += 1
            if not low - 1e-6 <= target <= high + 1e-6:
                self.outside_count += 1
                if len(self.outside) < 20:
                    self.outside.append(f"{name}: {line.strip().decode(errors='replace')} -> {target:g} outside "
                                        f"{low:g} .. {high:g}")
