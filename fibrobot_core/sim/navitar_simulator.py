"""A simulated Navitar controller: two motors behind the 7-byte register
protocol, with checksum checks (a bad frame gets no reply, as a real
controller would ignore it) and moves that take time on a clock."""

from __future__ import annotations

from dataclasses import dataclass, field

from fibrobot_core.hardware import navitar as nav


@dataclass
class SimMotor:
    position: float = 0.0
    target: float = 0.0
    max_steps: int = 26000
    speed_steps_s: float = 20000.0
    t_last: float | None = None


@dataclass
class NavitarSimulator:
    clock: object
    motors: dict[int, SimMotor] = field(default_factory=lambda: {1: SimMotor(), 2: SimMotor(max_steps=40000)})
    bad_frames: int = 0

    def _advance(self, m: SimMotor) -> None:
        now = self.clock.now()
        dt = 0.0 if m.t_last is None else now - m.t_last
        m.t_last = now
        step = m.speed_steps_s * dt
        gap = m.target - m.position
        m.position = m.target if abs(gap) <= step else m.position + (step if gap > 0 else -step)

    def handle(self, frame: bytes) -> bytes | None:
        if len(frame) != 7 or frame[0] != nav.START or sum(frame) & 0xFF:
            self.bad_frames += 1
            return None
        write = bool(frame[1] & nav.WRITE)
        reg = frame[1] & 0x7F
        value = int.from_bytes(frame[2:6], "little", signed=True)
        if reg == nav.REG_PRODUCT_ID:
            return nav.encode(reg, nav.PRODUCT_ID)
        motor, base = (reg >> 4), reg & 0x0F | 0x10
        m = self.motors.get(motor)
        if m is None:
            return nav.encode(reg, 0)
        self._advance(m)
        if base == nav.REG_TARGET and write:
            m.target = min(max(value, 0), m.max_steps)
        elif base == nav.REG_INCREMENT and write:
            m.target = min(max(m.position + value, 0), m.max_steps)
        elif base == nav.REG_LIMIT and write:
            m.target = {0: 0, 1: m.max_steps}.get(value, m.position)
        if base == nav.REG_POSITION:
            return nav.encode(reg, round(m.position))
        if base == nav.REG_STATUS:
            return nav.encode(reg, 0 if m.position == m.target else 1)
        if base == nav.REG_MAX_STEPS:
            return nav.encode(reg, m.max_steps)
        return nav.encode(reg, value)
