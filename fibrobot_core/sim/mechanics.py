"""The simulated sample's mechanics: the forces on the jaws, and what breaks or slips.

The simulator decides a test's outcome from physical quantities of its own, drawn per sample and
never read from the planner's rules or from what the software will report:

- each fiber has an elastic modulus ``E`` and a tensile strength (log-normal, :class:`MechanicsParams`),
  a collapsed-ribbon cross-section (its width times ``thickness_fraction``) and, along its length,
  one weakest place (70-85 % of its strength) and elsewhere a next-weakest (80-97 %): a span
  breaks at the weaker of what it holds, unless a jaw weakened the fiber more;
- each bond has a shear strength (the handling model's draw, log-normal);
- each closed jaw holds the fiber up to a static friction limit that depends on how it sits on it
  (:func:`jaw_hold_uN`: centred, square to the fiber, on a straight section, pressed in); past it the
  jaw slides until the force is down to the kinetic share (stick-slip);
- the jaw's squeeze weakens the fiber where it presses (:func:`strength_at_jaw`);
- the gripper and the force sensor are springs in series with the specimen.

Three load paths (a "chain") are recognised from what the jaws hold:

- **bond**: a bond's primary held by two jaws and its secondary by a third: the secondary's section
  from that jaw to the bond is pulled (extension = the jaw's distance from the bond less the
  section's arc length), in series with the bond's own shear compliance; the bond breaks at its
  shear strength;
- **tensile**: a fiber held by two jaws (and no bond pulled off it): the free span between the jaws
  is pulled (extension = the jaws' distance less the arc length between them); it breaks at the
  weaker of its span's weakest place and the fiber at either jaw;
- **probe**: a fiber held by two jaws and a third, closed on nothing, pushing across the span: a
  clamped-clamped beam under a point load, ``F = 3 E I L^3 / (a^3 b^3) * deflection`` (``a``, ``b``:
  the load's distances from the clamps; ``I = t w^3 / 12``, the ribbon bent in its own plane, as
  the probe pushes in the glass plane), once the slack the span had is taken up.

A closed or open jaw that meets the rig's reference force sensor (a vertical post on the stage
carriage, :class:`Post`) presses it with the gripper, its sensor and the post as springs in series.

Forces are µN, lengths µm, stiffnesses N/m (= µN/µm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class MechanicsParams:
    modulus_median_GPa: float = 25.0  # softwood kraft fibers: 10-40 GPa (assumed median, of the order reported)
    modulus_sigma: float = 0.25  # of the log
    strength_median_MPa: float = 600.0  # tensile strength of the fiber wall (assumed, of the order reported)
    strength_sigma: float = 0.25
    thickness_fraction: float = 0.2  # the collapsed fiber's thickness over its width
    jaw_hold_uN: float = 250_000.0  # a well-seated jaw's static friction limit (250 mN)
    kinetic_fraction: float = 0.7  # a sliding jaw holds this share of its static limit
    jaw_damage_per_um: float = 0.08  # the fiber's strength at the jaw falls by this share per µm of squeeze
    jaw_damage_max: float = 0.6
    gripper_stiffness_N_per_m: float = 4000.0  # the gripper arm and jaw, along the pull
    bond_stiffness_N_per_m: float = 20_000.0  # the bond's own shear compliance


JAW_HALF_WIDTH_UM = 30.0  # assumed: a jaw pair's half-width where it meets the post (the software finds the contact)


@dataclass(frozen=True)
class Post:
    """The reference force sensor: a vertical post of ``radius_um`` up to ``top_um`` (stage frame z), its own
    spring ``stiffness_N_per_m``; :meth:`Mechanics.evaluate` is told where its axis is now."""

    radius_um: float
    top_um: float
    stiffness_N_per_m: float


@dataclass(frozen=True)
class FiberMaterial:
    modulus_GPa: float
    strength_MPa: float
    thickness_um: float
    width_um: float
    weakest_at: float  # where along the fiber (0..1 of its length) its weakest place lies
    weakest_share: float  # its strength there, as a share of the fiber's
    rest_share: float = 1.0  # the strength of its weakest place elsewhere (a span without the weakest place)
    rest_at: float = 0.5  # where that place lies in a span (0..1 of the free span, from the jaw nearer the start)

    @property
    def area_um2(self) -> float:
        return self.width_um * self.thickness_um

    def stiffness_N_per_m(self, length_um: float) -> float:
        """E A / L: GPa * µm^2 / µm = 1e9 * 1e-12 / 1e-6 N/m = 1e3 N/m."""
        return self.modulus_GPa * self.area_um2 / max(length_um, 1e-6) * 1e3

    @property
    def bending_EI_Nm2(self) -> float:
        """E I with I = t w^3 / 12 (the ribbon bent in its own plane): GPa * µm^4 = 1e-15 N m^2."""
        return self.modulus_GPa * self.thickness_um * self.width_um ** 3 / 12.0 * 1e-15

    def break_force_uN(self, share: float = 1.0) -> float:
        """strength * area: MPa * µm^2 = 1e6 * 1e-12 N = 1 µN."""
        return self.strength_MPa * share * self.area_um2


@dataclass(frozen=True)
class Seating:
    """How a closed jaw sits on its fiber (the simulator's truth at the close)."""

    lateral_um: float  # the fiber's centre from the jaws' middle
    opening_um: float  # the opening the jaws closed from
    angle_deg: float  # the fiber's deviation from square to the jaws
    straightness: float  # chord over arc of the fiber's section inside the jaws (1: straight)
    squeeze_um: float  # how far the jaws pressed into the fiber


def jaw_hold_uN(seat: Seating, params: MechanicsParams) -> float:
    """The jaw's static friction limit: full for a jaw centred, square, on a straight section, pressed
    in a few µm; less for each departure (a jaw off centre grips the fiber's flank; askew, a shorter
    contact; on a curved section, only its crest; barely pressed, little normal force)."""
    centred = max(0.0, 1.0 - (seat.lateral_um / max(seat.opening_um / 2, 1e-6)) ** 2)
    square = math.cos(math.radians(min(seat.angle_deg, 89.0)))
    straight = max(0.0, min(1.0, seat.straightness)) ** 6
    pressed = 1.0 - math.exp(-max(seat.squeeze_um, 0.0) / 0.5)
    return params.jaw_hold_uN * (0.15 + 0.85 * centred * square * straight) * pressed


def strength_at_jaw(seat: Seating, params: MechanicsParams) -> float:
    """The share of the fiber's strength left where the jaw presses (its squeeze damages the wall)."""
    return 1.0 - min(params.jaw_damage_max, params.jaw_damage_per_um * max(seat.squeeze_um, 0.0))


@dataclass
class Hold:
    gripper: str
    fiber: int
    arc_um: float  # where along the fiber the jaw closed (from its first point)
    seat: Seating
    limit_uN: float  # static friction limit
    tip_um: np.ndarray | None = None  # where the jaw's tip was when it closed (stage frame)
    slip_um: float = 0.0  # how far the fiber has slid through the jaw
    grip_um: np.ndarray | None = None  # where the fiber is held, from the jaw's tip (the fiber's centre inside
    # the jaws when they closed: a pull's line runs through it, not through the jaws' bottom)

    def point(self, tips) -> np.ndarray:
        """Where the held fiber is now, the jaw at ``tips[gripper]``."""
        tip = np.asarray(tips[self.gripper], dtype=float)
        return tip if self.grip_um is None else tip + self.grip_um

    def point_at_close(self) -> np.ndarray | None:
        return None if self.tip_um is None else self.tip_um + (0.0 if self.grip_um is None else self.grip_um)


@dataclass(frozen=True)
class Failure:
    kind: str  # "bond broke", "fiber broke", "fiber broke at the jaw"
    force_uN: float  # the load when it failed
    time_s: float
    bond: int | None = None
    fiber: int | None = None
    gripper: str | None = None  # the jaw it broke at (fiber broke at the jaw)
    arc_um: float | None = None  # a fiber's break: where along it (from its first point)


@dataclass
class ChainState:
    """One load path's truth over a test (what :func:`simulated_truth` exports)."""

    kind: str
    peak_uN: float = 0.0
    stiffness_N_per_m: float = 0.0  # the specimen's own (without gripper and sensor)
    rig_N_per_m: float = 0.0  # the rig's springs in series with it (the grippers' and the sensor's)
    length_um: float = 0.0  # the section or span loaded
    rest_um: float | None = None  # its length unloaded: its arc, or the jaws' distance when the chain formed if
    # longer (a jaw that closed beside the fiber's line drew it over, as the jaws centre it: no tension from that)
    bending_EI_Nm2: float | None = None
    slips: int = 0
    failure: Failure | None = None


@dataclass
class Mechanics:
    """Forces on the jaws for the grasps the handling model reports (:meth:`hold`, :meth:`let_go`),
    evaluated at the jaws' true positions (:meth:`evaluate`)."""

    fibers: list[FiberMaterial]
    arcs: list[np.ndarray]  # per fiber: arc length at each centerline point (µm)
    bond_strength_uN: list[float]
    bond_arc_um: list[tuple[float, float]]  # per bond: the crossing's arc on the primary, on the secondary
    bond_fibers: list[tuple[int, int]]  # per bond: (the fiber held, the fiber pulled): (primary, secondary) until
    # a test holds them the other way round
    params: MechanicsParams = field(default_factory=MechanicsParams)
    jaw_length_um: float = 200.0  # the jaws' extent along the fiber: the fiber inside them is clamped
    sensor_stiffness_N_per_m: dict[str, float] = field(default_factory=dict)  # gripper -> its sensor's spring
    post: Post | None = None  # the rig's reference force sensor

    def __post_init__(self):
        self.holds: dict[str, Hold] = {}
        self.failures: list[Failure] = []
        self.broken_bonds: set[int] = set()
        self.broken_fibers: dict[int, Failure] = {}
        self.forces: dict[str, np.ndarray] = {}  # gripper -> force on its jaw (µN, stage frame), last evaluated
        self.chains: dict[tuple, ChainState] = {}
        self.loaded_by: dict[str, tuple] = {}  # gripper -> the chain that last loaded it
        self.post_force_uN = np.zeros(3)  # the force the jaws exert on the reference post (stage frame)

    # -- the handling model's news -----------------------------------------------------------
    def hold(self, gripper: str, fiber: int, arc_um: float, seat: Seating, tip_um=None, fiber_at_um=None) -> None:
        """Gripper's jaws closed on ``fiber`` at ``arc_um`` along it, seated as ``seat``, its tip at ``tip_um``,
        the fiber's centre between them at ``fiber_at_um`` (stage frame; None: at the tip)."""
        tip = None if tip_um is None else np.asarray(tip_um, dtype=float).copy()
        grip = None if tip is None or fiber_at_um is None else np.asarray(fiber_at_um, dtype=float) - tip
        self.holds[gripper] = Hold(gripper, fiber, arc_um, seat, jaw_hold_uN(seat, self.params), tip, grip_um=grip)

    def let_go(self, gripper: str) -> None:
        self.holds.pop(gripper, None)
        self.forces.pop(gripper, None)

    # -- springs in series ---------------------------------------------------------------------
    def _series(self, grippers, *specimen_N_per_m: float) -> float:
        compliance = sum(1.0 / k for k in specimen_N_per_m) + 1.0 / self._rig(grippers)
        return 1.0 / compliance

    def _rig(self, grippers) -> float:
        """The stiffness of the rig's springs in series: each gripper's, and its force sensor's."""
        compliance = 0.0
        for g in grippers:
            compliance += 1.0 / self.params.gripper_stiffness_N_per_m
            k_sensor = self.sensor_stiffness_N_per_m.get(g)
            if k_sensor:
                compliance += 1.0 / k_sensor
        return 1.0 / compliance

    def _held_by(self, fiber: int) -> list[Hold]:
        return sorted((h for h in self.holds.values() if h.fiber == fiber), key=lambda h: h.arc_um)

    # -- evaluation ------------------------------------------------------------------------------
    def evaluate(self, tips: dict[str, np.ndarray], crossing_now, now_s: float,
                 probes: dict[str, tuple[np.ndarray, float, float]] | None = None,
                 post_at_um: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The force on each jaw (µN, stage frame) with the jaws at ``tips`` (stage frame, the jaw's tip);
        ``crossing_now(b)``: bond ``b``'s crossing point now (stage frame); ``probes``: grippers closed on
        nothing, as (tip, heading unit vector in the glass plane, jaw height µm); ``post_at_um``: the
        reference post's axis now (stage frame, x y).  Bonds and fibers that reach their strength break
        here, jaws past their limit slide."""
        forces: dict[str, np.ndarray] = {g: np.zeros(3) for g in tips}
        self._on_post(tips, forces, post_at_um)
        pulled_fibers = set()
        for b in range(len(self.bond_arc_um)):
            chain = self._bond_chain(b)
            if chain is None:
                continue
            holders, puller = chain
            s_secondary = self.bond_arc_um[b][1]  # (the pulled fiber's: as the chain found them)
            pulled_fibers.add(self.bond_fibers[b][0])
            x = np.asarray(crossing_now(b), dtype=float)
            tip = puller.point(tips)  # (the secondary where W's jaws hold it)
            length = abs(puller.arc_um - s_secondary)
            material = self.fibers[puller.fiber]
            k_spec = 1.0 / (1.0 / material.stiffness_N_per_m(length) + 1.0 / self.params.bond_stiffness_N_per_m)
            k = self._series([puller.gripper], k_spec)
            state = self.chains.setdefault(("bond", b), ChainState("bond", length_um=length, stiffness_N_per_m=k_spec,
                                                                    rig_N_per_m=self._rig([puller.gripper])))
            self.loaded_by[puller.gripper] = ("bond", b)
            if state.rest_um is None:  # the jaws' distance as they closed (the crossing where its holders closed)
                moved = [tips[h.gripper] - h.tip_um for h in holders if h.tip_um is not None and h.gripper in tips]
                x0 = x - (np.mean(moved, axis=0) if moved else 0.0)
                tip0 = puller.point_at_close() if puller.tip_um is not None else tip
                state.rest_um = max(length, float(np.linalg.norm(np.asarray(tip0) - x0)))
            f, direction = self._pull(("bond", b), tip, x, state.rest_um, k, [puller], now_s)
            if f >= self.bond_strength_uN[b]:
                f = self.bond_strength_uN[b]
                self._fail(Failure("bond broke", f, now_s, bond=b), state)
                self.broken_bonds.add(b)
            state.peak_uN = max(state.peak_uN, f)
            forces[puller.gripper] = forces[puller.gripper] + f * direction
        for fiber in {h.fiber for h in self.holds.values()}:
            if fiber in self.broken_fibers or fiber in pulled_fibers:
                continue
            held = self._held_by(fiber)
            if len(held) != 2:
                continue
            a, b = held
            probe = self._probe_on(fiber, a, b, tips, probes or {})
            if probe is not None:
                g, f, direction = probe
                forces[g] = forces[g] + f * direction
                continue
            self._tensile(fiber, a, b, tips, forces, now_s)
        self.forces = forces
        return forces

    def _on_post(self, tips, forces, post_at_um) -> None:
        """Each jaw pressed into the reference post's side: its overlap times the springs in series (the
        gripper's, its sensor's, the post's), along the post's normal."""
        self.post_force_uN = np.zeros(3)
        if self.post is None or post_at_um is None:
            return
        centre = np.asarray(post_at_um, dtype=float)[:2]
        for g, q in tips.items():
            if q[2] > self.post.top_um:  # the jaw's bottom (its tip) above the post's top
                continue
            r = np.asarray(q[:2], dtype=float) - centre
            d = float(np.linalg.norm(r))
            overlap = self.post.radius_um + JAW_HALF_WIDTH_UM - d
            if overlap <= 0 or d <= 0:
                continue
            k = 1.0 / (1.0 / self.post.stiffness_N_per_m + 1.0 / self._rig([g]))
            push = k * overlap * np.array([r[0] / d, r[1] / d, 0.0])
            forces[g] = forces[g] + push
            self.post_force_uN = self.post_force_uN - push
            self.loaded_by[g] = ("reference",)

    def rig_compliance_um_per_uN(self, gripper: str) -> float:
        """The truth of a gripper's load path: its own spring and its sensor's in series (µm per µN)."""
        return 1.0 / self._rig([gripper])

    def _bond_chain(self, b: int):
        if b in self.broken_bonds:
            return None
        primary, secondary = self.bond_fibers[b]
        for held, pulled in ((primary, secondary), (secondary, primary)):
            holders, pullers = self._held_by(held), self._held_by(pulled)
            if len(holders) >= 2 and len(pullers) == 1:
                self.bond_fibers[b] = (held, pulled)
                if (held, pulled) != (primary, secondary):
                    s = self.bond_arc_um[b]
                    self.bond_arc_um[b] = (s[1], s[0])
                return holders, pullers[0]
        return None

    def _pull(self, key, tip_a, tip_b, length_um: float, k: float, sliding: list[Hold], now_s: float):
        """The tension of a section of ``length_um`` between ``tip_a`` and ``tip_b`` (springs of ``k`` in
        series), the jaws in ``sliding`` giving way past their limits; returns (force, unit vector from
        a to b)."""
        span = np.asarray(tip_b, dtype=float) - np.asarray(tip_a, dtype=float)
        chord = float(np.linalg.norm(span))
        direction = span / chord if chord > 0 else np.zeros(3)
        slip = sum(h.slip_um for h in sliding)
        f = k * max(0.0, chord - length_um - slip)
        weakest = min(sliding, key=lambda h: h.limit_uN)
        if f > weakest.limit_uN:  # the weaker jaw slides until its kinetic share is left
            kinetic = self.params.kinetic_fraction * weakest.limit_uN
            weakest.slip_um += (f - kinetic) / k
            f = kinetic
            state = self.chains.get(key)
            if state is not None:
                state.slips += 1
        return f, direction

    def _tensile(self, fiber: int, a: Hold, b: Hold, tips, forces, now_s: float) -> None:
        material = self.fibers[fiber]
        jaw_um = self.jaw_length_um
        length = max(abs(b.arc_um - a.arc_um) - jaw_um, 1.0)  # the free span (the fiber inside a jaw does not stretch)
        k_spec = material.stiffness_N_per_m(length)
        k = self._series([a.gripper, b.gripper], k_spec)
        pa, pb = a.point(tips), b.point(tips)  # (the fiber where each jaw holds it)
        chord_free = np.linalg.norm(pb - pa) - jaw_um
        ta = pa
        tb = ta + (pb - ta) * (chord_free / max(np.linalg.norm(pb - ta), 1e-9))
        state = self.chains.setdefault(("tensile", fiber), ChainState(
            "tensile", length_um=length, stiffness_N_per_m=k_spec, rig_N_per_m=self._rig([a.gripper, b.gripper])))
        self.loaded_by[a.gripper] = self.loaded_by[b.gripper] = ("tensile", fiber)
        if state.rest_um is None:  # the jaws' distance as they closed
            t0a = a.point_at_close() if a.tip_um is not None else pa
            t0b = b.point_at_close() if b.tip_um is not None else pb
            state.rest_um = max(length, float(np.linalg.norm(t0b - t0a) - jaw_um))
        f, direction = self._pull(("tensile", fiber), ta, tb, state.rest_um, k, [a, b], now_s)
        # where it breaks: its span's weakest place, or at a jaw the squeeze weakened more
        s_lo, s_hi = sorted((a.arc_um, b.arc_um))
        total = float(self.arcs[fiber][-1])
        half = jaw_um / 2
        weakest = material.weakest_at * total
        weakest_in_span = s_lo + half <= weakest <= s_hi - half
        in_span = weakest if weakest_in_span else s_lo + half + material.rest_at * (s_hi - s_lo - jaw_um)
        limits = [(material.break_force_uN(material.weakest_share if weakest_in_span else material.rest_share),
                   None, in_span)]
        limits += [(material.break_force_uN(strength_at_jaw(h.seat, self.params)), h.gripper,
                    h.arc_um + (half if h.arc_um == s_lo else -half)) for h in (a, b)]  # at the jaw's inner edge
        force_limit, at_jaw, where = min(limits, key=lambda t: t[0])
        if f >= force_limit:
            f = force_limit
            kind = "fiber broke" if at_jaw is None else "fiber broke at the jaw"
            failure = Failure(kind, f, now_s, fiber=fiber, gripper=at_jaw, arc_um=float(where))
            self._fail(failure, state)
            self.broken_fibers[fiber] = failure
        state.peak_uN = max(state.peak_uN, f)
        forces[a.gripper] = forces[a.gripper] + f * direction
        forces[b.gripper] = forces[b.gripper] - f * direction

    def _probe_on(self, fiber: int, a: Hold, b: Hold, tips, probes):
        """A probe pushing across the span between ``a`` and ``b``: (its gripper, force, unit vector on it)."""
        ta, tb = tips[a.gripper], tips[b.gripper]
        chord = float(np.linalg.norm(tb - ta))
        if chord <= 0:
            return None
        u = (tb - ta) / chord
        jaw_um = self.jaw_length_um
        for g, (q, heading, height_um) in probes.items():
            along = float((q - ta) @ u)
            if not jaw_um / 2 < along < chord - jaw_um / 2:
                continue  # beside the span, not on it
            on_line = ta + along * u
            # the line joins the holding jaws' tips (their bottoms): the fiber lies a little above it, inside them
            if not q[2] - 0.25 * height_um <= on_line[2] <= q[2] + height_um:
                continue  # above or below the jaw
            h = np.array([heading[0], heading[1], 0.0])
            across = h - (h @ u) * u
            n = float(np.linalg.norm(across))
            if n < 1e-6:
                continue
            across /= n
            deflection = float((q - on_line) @ across)  # how far the probe's tip is past the straight span
            length = chord - jaw_um  # the free span between the clamps
            arc = max(abs(b.arc_um - a.arc_um) - jaw_um, length)
            slack = 0.5 * math.sqrt(max(arc ** 2 - length ** 2, 0.0))  # a slack span is first drawn straight
            x_a = along - jaw_um / 2
            x_b = length - x_a
            material = self.fibers[fiber]
            k_beam = 3.0 * material.bending_EI_Nm2 * (length * 1e-6) ** 3 / ((x_a * 1e-6) ** 3 * (x_b * 1e-6) ** 3)
            key = ("probe", fiber)
            state = self.chains.setdefault(key, ChainState("probe", length_um=length, stiffness_N_per_m=k_beam,
                                                           rig_N_per_m=self._rig([g]),
                                                           bending_EI_Nm2=material.bending_EI_Nm2))
            self.loaded_by[g] = key
            k = self._series([g], k_beam)
            f = k * max(0.0, deflection - slack)
            state.peak_uN = max(state.peak_uN, f)
            return g, f, -across  # the span pushes the probe back
        return None

    def _fail(self, failure: Failure, state: ChainState) -> None:
        self.failures.append(failure)
        state.failure = failure


def draw_mechanics(scene, bond_strength_uN: list[float], *, seed: int, params: MechanicsParams | None = None,
                   jaw_length_um: float = 200.0, sensor_stiffness_N_per_m: dict[str, float] | None = None
                   ) -> Mechanics:
    """The sample's mechanics: each fiber's material drawn (seeded), the bonds' strengths given."""
    p = params or MechanicsParams()
    rng = np.random.default_rng(20_000 + seed)
    fibers, arcs = [], []
    for fiber in scene.fibers:
        line = fiber.centerline_um
        arcs.append(np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))]))
        fibers.append(FiberMaterial(
            modulus_GPa=float(p.modulus_median_GPa * np.exp(rng.normal(0.0, p.modulus_sigma))),
            strength_MPa=float(p.strength_median_MPa * np.exp(rng.normal(0.0, p.strength_sigma))),
            thickness_um=float(fiber.width_um * p.thickness_fraction), width_um=float(fiber.width_um),
            weakest_at=float(rng.uniform(0.0, 1.0)), weakest_share=float(rng.uniform(0.7, 0.85)),
            rest_share=float(rng.uniform(0.8, 0.97)), rest_at=float(rng.uniform(0.05, 0.95))))
    bond_arcs = []
    for bond in scene.bonds:
        x = np.asarray(bond.crossing_um[:2], dtype=float)
        bond_arcs.append(tuple(float(arcs[k][int(np.argmin(np.hypot(*(scene.fibers[k].centerline_um[:, :2] - x).T)))])
                               for k in (bond.primary, bond.secondary)))
    return Mechanics(fibers=fibers, arcs=arcs, bond_strength_uN=list(bond_strength_uN), bond_arc_um=bond_arcs,
                     bond_fibers=[(b.primary, b.secondary) for b in scene.bonds], params=p,
                     jaw_length_um=float(jaw_length_um), sensor_stiffness_N_per_m=dict(sensor_stiffness_N_per_m or {}))
