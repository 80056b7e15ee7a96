"""A simulated Navitar controller: two stepper motors behind the 7-byte
register protocol, with checksum checks (a bad frame gets no reply, as a real
controller would ignore it) and moves that take time on a clock.

Each motor has a **step count** (what register 0x_2 reads) and a **physical
position** (steps from the edge of its home sensor, the simulator's truth).
At power-up the count reads 0 wherever the motor was left
(``power_up_steps``): the controller does not know where it is, as a real
one does not, until it is homed (0 to register 0x_3: drive into the home
sensor, come off it to its edge, the count set to 0 there).  A move turns
the motor by the commanded steps; against a mechanical end the motor stalls
(the count goes on, the optics do not), so an unhomed motor's count can say
anything.  The status register's low byte is the motion phase (0 idle,
1 driving to home, 2 coming off home, 3 driving to limit, 4 seeking forward,
7 seeking reverse), bit 8 the home sensor, bit 9 the limit sensor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fibrobot_core.hardware import navitar as nav

IDLE, TO_HOME, OFF_HOME, TO_LIMIT, FORWARD, REVERSE = 0, 1, 2, 3, 4, 7
ON_HOME, ON_LIMIT = 1 << 8, 1 << 9


@dataclass
class SimMotor:
    max_steps: int = 26000
    speed_steps_s: float = 20000.0
    power_up_steps: float = 11000.0  # where the motor was left when the controller was powered up
    home_sensor_steps: float = 300.0  # the home sensor's width, below the edge (physical 0)
    count: float = 0.0
    target: float = 0.0
    phase: int = IDLE
    physical: float = field(default=None)  # type: ignore[assignment]  (power_up_steps unless given)
    homings: int = 0
    t_last: float | None = None

    def __post_init__(self):
        if self.physical is None:
            self.physical = float(self.power_up_steps)

    @property
    def position(self) -> float:
        """The step count the controller reports."""
        return self.count

    def status(self) -> int:
        bits = ON_HOME if self.physical < 0 else 0
        if self.physical >= self.max_steps:
            bits |= ON_LIMIT
        return self.phase | bits

    def _turn(self, delta: float) -> None:
        """The motor turns by ``delta`` steps: the count follows, the mechanics stop at their ends."""
        self.count += delta
        self.physical = min(max(self.physical + delta, -self.home_sensor_steps), float(self.max_steps))

    def advance(self, dt: float) -> None:
        budget = self.speed_steps_s * dt
        while budget > 0 and self.phase != IDLE:
            if self.phase in (FORWARD, REVERSE):
                gap = self.target - self.count
                step = min(abs(gap), budget)
                self._turn(step if gap > 0 else -step)
                budget -= step
                if abs(self.target - self.count) < 1e-9:
                    self.count = self.target
                    self.phase = IDLE
            elif self.phase == TO_HOME:  # into the sensor, half its width
                gap = self.physical + self.home_sensor_steps / 2
                step = min(max(gap, 0.0), budget)
                self._turn(-step)
                budget -= step
                if self.physical <= -self.home_sensor_steps / 2 + 1e-9:
                    self.phase = OFF_HOME
            elif self.phase == OFF_HOME:  # out to its edge: the count's 0
                step = min(-self.physical, budget)
                self._turn(step)
                budget -= step
                if self.physical >= -1e-9:
                    self.physical, self.count, self.target, self.phase = 0.0, 0.0, 0.0, IDLE
                    self.homings += 1
            elif self.phase == TO_LIMIT:
                step = min(self.max_steps - self.physical, budget)
                self._turn(step)
                budget -= step
                if self.physical >= self.max_steps:
                    self.target, self.phase = self.count, IDLE

    def seek(self, target: float) -> None:
        self.target = float(min(max(target, 0), self.max_steps))
        self.phase = IDLE if self.target == self.count else FORWARD if self.target > self.count else REVERSE


@dataclass
class NavitarSimulator:
    clock: object
    motors: dict[int, SimMotor] = field(default_factory=lambda: {
        1: SimMotor(power_up_steps=11000.0), 2: SimMotor(max_steps=40000, power_up_steps=23000.0)})
    bad_frames: int = 0

    def _advance(self, m: SimMotor) -> None:
        now = self.clock.now()
        dt = 0.0 if m.t_last is None else now - m.t_last
        m.t_last = now
        m.advance(dt)

    def physical_steps(self, motor: int) -> float:
        """Where motor ``motor`` truly is (steps from its home sensor's edge), now: the optics' truth."""
        m = self.motors[motor]
        self._advance(m)
        return m.physical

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
            m.seek(value)
        elif base == nav.REG_INCREMENT and write:
            m.seek(m.count + value)
        elif base == nav.REG_LIMIT and write:
            if value == nav.LIMIT_HOME:
                m.phase = TO_HOME
            elif value == nav.LIMIT_FAR:
                m.phase = TO_LIMIT
            elif value == nav.LIMIT_ABORT:
                m.target, m.phase = m.count, IDLE
        if base == nav.REG_POSITION:
            return nav.encode(reg, round(m.count))
        if base == nav.REG_STATUS:
            return nav.encode(reg, m.status())
        if base == nav.REG_MAX_STEPS:
            return nav.encode(reg, m.max_steps)
        return nav.encode(reg, value)
