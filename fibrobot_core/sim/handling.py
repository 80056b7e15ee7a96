"""What happens to the sample when the simulated grippers act on it.

The model watches the gripper channels of the simulated controllers (a
callback when a gripper's move ends) and the manipulators' true tip
positions:

- a closing gripper's jaws are stopped by the fibers between them (the
  obstacle of its simulated channel, :mod:`~fibrobot_core.sim.jaw_contact`:
  they stall at the fibers' extent across them, less what the fibers give);
- a gripper that *closes* (opening falls below ``CLOSED_UM``) is judged by
  :func:`~fibrobot_core.sim.grasp_judge.judge_grasp` at its tip: the true
  tip point, the closing direction of its mount, the opening it closed from,
  the jaw bottom's height and how far the jaws pressed into the fibers (the
  squeeze, from where they physically stopped); the verdict (holds, or the
  first condition that failed) is kept;
- a fiber held by two or more grippers whose tips have all risen
  ``LIFT_UM`` above where they closed has come up: it leaves the glass and
  is no longer seen (out of focus, off the sample);
- the forces on the jaws, and what breaks or slips, come from the sample's
  mechanics (:mod:`~fibrobot_core.sim.mechanics`: each fiber's modulus and
  strength, each bond's shear strength, each jaw's friction limit from how
  it sits on the fiber): a bond whose primary is held (N and S) and whose
  secondary is pulled by a third jaw breaks when the pull reaches its shear
  strength, and the secondary fiber follows that gripper until released;
- a gripper that opens lets go: a fiber that was lifted is gone for good
  (it went to the tester), anything else stays where it now lies.

Bond strengths are drawn per bond from a log-normal distribution (median
``BOND_STRENGTH_MEDIAN_MN``; assumed, of the order reported for softwood
kraft fiber bonds).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field, replace

import numpy as np

from fibrobot_core.sim.grasp_judge import GraspCommand, JudgeParams, Verdict, judge_grasp
from fibrobot_core.sim.jaw_contact import DRY_GIVE, WET_GIVE, Jaws, contact_opening_um, extent_between
from fibrobot_core.sim.mechanics import Mechanics, Post, Seating, draw_mechanics
from fibrobot_core.sim.mounts import MOUNTS
from fibrobot_core.sim.scene import FiberScene
from fibrobot_core.sim.stage import scene_on_stage, stage_transform

CLOSED_UM = 60.0  # a gripper below this opening has closed (on a fiber, or on nothing)
LIFT_UM = 100.0  # tips this far above where they closed: the fiber is off the glass
BOND_STRENGTH_MEDIAN_MN = 4.0
BOND_STRENGTH_SIGMA = 0.5  # of the log


@dataclass
class Grip:
    gripper: str
    verdict: Verdict
    closed_tip_um: np.ndarray  # stage frame, where the tip was when the jaws closed

    @property
    def fiber(self) -> int | None:
        return self.verdict.fiber if self.verdict.holds else None


@dataclass
class BondBreak:
    bond: int
    force_mN: float
    time_s: float


@dataclass
class HandlingLog:
    grasps: list[tuple[str, Verdict]] = field(default_factory=list)  # every close, in order
    breaks: list[BondBreak] = field(default_factory=list)
    lifted: list[int] = field(default_factory=list)  # fibers that came up


class HandlingModel:
    def __init__(self, sim, scene: FiberScene, *, seed: int = 0, judge: JudgeParams | None = None):
        self.sim = sim
        self.judge = judge or JudgeParams.for_gripper(sim.profile.gripper)
        self._lock = threading.RLock()
        self._grippers = self._gripper_channels()
        self.give = WET_GIVE if sim.profile.layout == "top" else DRY_GIVE  # Fibrobot I's fibers are wet
        # gripper -> its force sensor's own spring (the simulated sensor's, in series with what it measures)
        self.sensor_stiffness_N_per_m: dict[str, float] = {
            s.attached_to: s.simulated.stiffness_N_per_m for s in sim.profile.force_sensors
            if s.attached_to in self._grippers and s.simulated is not None}
        for unit in {id(u): u for u, _ch in self._grippers.values()}.values():
            unit.on_settled.append(lambda ch, pos, unit=unit: self._settled_on(unit, ch, pos))
        for g, (unit, ch) in self._grippers.items():
            unit.channels[ch].obstacle = lambda frm, to, g=g: self._jaw_obstacle(g, frm, to)
        self.load(scene, seed=seed)

    def load(self, scene: FiberScene, *, seed: int = 0) -> None:
        """A fresh sample: nothing held, nothing lifted or broken."""
        with self._lock:
            self.scene = scene
            self.grips: dict[str, Grip] = {}
            self.gone: set[int] = set()  # fibers lifted and released elsewhere
            self.broken: set[int] = set()  # bonds
            self.pulled: dict[int, int] = {}  # broken bond -> the fiber pulled away from it
            self.offsets: dict[int, np.ndarray] = {}  # fiber -> XY displacement after a break
            self.log = HandlingLog()
            rng = np.random.default_rng(10_000 + seed)
            self.bond_strength_mN = [float(BOND_STRENGTH_MEDIAN_MN * np.exp(rng.normal(0.0, BOND_STRENGTH_SIGMA)))
                                     for _ in scene.bonds]
            self.mechanics: Mechanics = draw_mechanics(scene, [f * 1000.0 for f in self.bond_strength_mN], seed=seed,
                                                       jaw_length_um=self.judge.jaw_length_um,
                                                       sensor_stiffness_N_per_m=self.sensor_stiffness_N_per_m)
            self.mechanics.post = self._post()
            self._opening = {g: self._opening_now(g) for g in self._grippers}

    def _post(self) -> Post | None:
        """The rig's reference post, if its profile has one: its sensors' own spring (the first's)."""
        reference = self.sim.profile.force_reference
        if reference is None:
            return None
        specs = {s.name: s for s in self.sim.profile.force_sensors}
        stiffness = specs[reference.sensors[0]].simulated.stiffness_N_per_m
        return Post(radius_um=reference.simulated.radius_um, top_um=reference.simulated.top_um,
                    stiffness_N_per_m=stiffness)

    # -- the simulator's side ------------------------------------------------
    def _gripper_channels(self) -> dict[str, tuple[object, int]]:
        units = self.sim.devices.units
        out = {}
        for spec in (*self.sim.profile.axes, *self.sim.profile.end_effectors):
            if spec.name.startswith("gripper.") and spec.controller in units:
                out[spec.name.split(".", 1)[1]] = (units[spec.controller], spec.channel)
        return out

    def _opening_now(self, gripper: str) -> float:
        unit, ch = self._grippers[gripper]
        return unit.channels[ch].truth() / 1000.0

    def _read_tips(self) -> dict[str, np.ndarray]:
        """The jaws' tips and the stage's pose, read off the simulated controllers: before this model's lock
        is taken (a controller's lock is held while its settle callbacks take this one: the other order
        would deadlock)."""
        self._pose = self.sim.true_stage_pose()
        self._angle_deg = self._pose[2]
        return {g: self.sim.true_tip_um(g) for g in self._grippers if g in self.sim.rig.manipulators}

    def _settled_on(self, unit, channel: int, position: float) -> None:
        for name, (u, ch) in self._grippers.items():
            if u is unit and ch == channel:
                self._gripper_settled(name, position / 1000.0)
                return

    def _gripper_settled(self, gripper: str, opening_um: float) -> None:
        tips = self._read_tips()
        with self._lock:
            self._tips = tips
            before = self._opening.get(gripper, opening_um)
            self._opening[gripper] = opening_um
            if opening_um < CLOSED_UM <= before:
                self._close(gripper, before, opening_um)
            elif opening_um >= CLOSED_UM > before:
                self._release(gripper)

    def _close(self, gripper: str, opening_um: float, closed_um: float) -> None:
        tip = self._tips[gripper]
        present = self._present_on_stage()
        extent = extent_between(present, self._jaws(gripper, tip, opening_um))
        cmd = GraspCommand(point_um=(float(tip[0]), float(tip[1])), closing_deg=MOUNTS[gripper].heading_deg,
                           opening_um=float(opening_um), jaw_bottom_um=float(tip[2]),
                           squeeze_um=round(extent - closed_um, 3) if extent > 0 else None)
        verdict = judge_grasp(present, cmd, self.judge)
        seen_as = verdict.fiber
        if verdict.fiber is not None:  # back to the sample's own fiber numbering
            verdict = replace(verdict, fiber=self._present_index[verdict.fiber])
        self.grips[gripper] = Grip(gripper, verdict, tip)
        if verdict.holds:
            self._hold(gripper, verdict, present.fibers[seen_as].centerline_um, tip, cmd)
        self.log.grasps.append((gripper, verdict))

    def _hold(self, gripper: str, verdict: Verdict, line_um: np.ndarray, tip: np.ndarray, cmd: GraspCommand) -> None:
        """The mechanics told of a jaw that holds: where along the fiber, and how it sits on it."""
        k = verdict.fiber
        arcs = self.mechanics.arcs[k]
        i = int(np.argmin(np.hypot(*(line_um[:, :2] - tip[:2]).T)))
        half = self.judge.jaw_length_um / 2
        inside = np.flatnonzero(np.abs(arcs - arcs[i]) <= half)
        j0, j1 = int(inside[0]), int(inside[-1])
        arc = float(arcs[j1] - arcs[j0])
        straightness = float(np.linalg.norm(line_um[j1] - line_um[j0]) / arc) if arc > 0 else 1.0
        m = verdict.measured
        self.mechanics.hold(gripper, k, float(arcs[i]), Seating(
            lateral_um=float(m.get("lateral_um", 0.0)), opening_um=float(cmd.opening_um),
            angle_deg=float(m.get("angle_from_perpendicular_deg", 0.0)), straightness=straightness,
            squeeze_um=float(m.get("squeeze_um", 1.0) if cmd.squeeze_um is not None else 1.0)), tip_um=tip,
            fiber_at_um=self._between_jaws(line_um[i], tip))

    def _between_jaws(self, fiber_um: np.ndarray, tip: np.ndarray) -> np.ndarray:
        """Where the closed jaws hold the fiber: centred between them (at the tip in the glass plane), at the fiber's
        height within the jaws' (from their bottom, the tip, to their top)."""
        z = float(np.clip(fiber_um[2], tip[2], tip[2] + self.judge.jaw_height_um))
        return np.array([tip[0], tip[1], z])

    def _present_on_stage(self) -> FiberScene:
        """The fibers on the glass now, where the stages put them (the jaws and the judge see them there)."""
        present = self._scene_for_judging()
        x, y, angle = self.sim.true_stage_pose()
        return scene_on_stage(present, angle_deg=angle, xy_um=(x, y), axis_um=self.sim.field_centre_um[:2])

    def _jaws(self, gripper: str, tip: np.ndarray, opening_um: float) -> Jaws:
        return Jaws(tip_um=tuple(float(v) for v in tip), closing_deg=MOUNTS[gripper].heading_deg,
                    opening_um=float(opening_um), height_um=self.judge.jaw_height_um,
                    length_um=self.judge.jaw_length_um)

    def _jaw_obstacle(self, gripper: str, frm: float, to: float) -> float | None:
        """The simulated channel's obstacle: a closing jaw (``frm`` -> ``to``, physical nm) is stopped
        where it meets the fibers between the jaws; opening is free."""
        if to >= frm or gripper not in self.sim.rig.manipulators:
            return None
        unit, ch = self._grippers[gripper]
        channel = unit.channels[ch]
        offset = channel.phys - channel.truth()  # physical position of the jaws' 0 opening (the mark's)
        tips = self._read_tips()
        with self._lock:
            self._tips = tips
            present = self._present_on_stage()
        extent = extent_between(present, self._jaws(gripper, tips[gripper], (frm - offset) / 1000.0))
        contact = contact_opening_um(extent, self.give)
        if contact is None:
            return None
        contact_phys = offset + math.ceil(contact * 1000.0)  # a whole nm: where the driver re-targets
        return contact_phys if to < contact_phys <= frm else None

    def _release(self, gripper: str) -> None:
        self.mechanics.let_go(gripper)
        grip = self.grips.pop(gripper, None)
        if grip is None or grip.fiber is None:
            return
        k = grip.fiber
        if self._lifted(k, extra=grip):
            self.gone.add(k)
        elif self._broken_secondary(k):
            self.offsets[k] = self._pull_offset(grip)

    # -- what the cameras see --------------------------------------------------
    def _holders(self, fiber: int, extra: Grip | None = None) -> list[Grip]:
        grips = list(self.grips.values()) + ([extra] if extra is not None else [])
        return [g for g in grips if g.fiber == fiber]

    def _lifted(self, fiber: int, extra: Grip | None = None) -> bool:
        holders = self._holders(fiber, extra)
        if len(holders) < 2:
            return False
        return all(self._tips[g.gripper][2] - g.closed_tip_um[2] >= LIFT_UM for g in holders)

    def _pull_offset(self, grip: Grip) -> np.ndarray:
        """How far the gripper has moved the fiber since it closed, in the sample's
        own frame (the stage may be turned: the tips move in the stage frame)."""
        d = (self._tips[grip.gripper] - grip.closed_tip_um)[:2]
        a = -np.radians(self._angle_deg)
        return np.array([np.cos(a) * d[0] - np.sin(a) * d[1], np.sin(a) * d[0] + np.cos(a) * d[1]])

    def _broken_secondary(self, fiber: int) -> bool:
        """Whether the fiber was pulled off a bond that broke (it follows its gripper)."""
        return fiber in self.pulled.values()

    def _update_bonds(self) -> None:
        """The mechanics evaluated with the jaws where they are now: the bonds it broke are broken."""
        self._evaluate()
        for b in sorted(self.mechanics.broken_bonds - self.broken):
            _held, pulled = self.mechanics.bond_fibers[b]
            failure = next(f for f in self.mechanics.failures if f.bond == b)
            self.broken.add(b)
            self.pulled[b] = pulled
            self.log.breaks.append(BondBreak(b, failure.force_uN / 1000.0, failure.time_s))

    def _evaluate(self) -> dict[str, np.ndarray]:
        """The forces on the jaws now (µN, stage frame), from the sample's mechanics (under the lock)."""
        x, y, angle = self._pose  # (read with the tips, before the lock)
        axis = self.sim.field_centre_um[:2]

        def crossing_now(b: int) -> np.ndarray:
            bond = self.scene.bonds[b]
            held = self.mechanics.bond_fibers[b][0]
            at = stage_transform(np.array([bond.crossing_um]), angle_deg=angle, xy_um=(x, y), axis_um=axis)[0]
            moved = [self._tips[g.gripper] - g.closed_tip_um for g in self._holders(held)]
            return at + (np.mean(moved, axis=0) if moved else 0.0)

        probes = {}  # closed jaws holding nothing push what they meet
        for g, opening in self._opening.items():
            if opening < CLOSED_UM and g in self._tips and (g not in self.grips or self.grips[g].fiber is None):
                a = np.radians(MOUNTS[g].heading_deg)  # the manipulator's +y in the stage frame
                probes[g] = (self._tips[g], np.array([-np.sin(a), np.cos(a)]), self.judge.jaw_height_um)
        reference = self.sim.profile.force_reference
        post = None if reference is None else stage_transform(
            np.array([[*reference.simulated.at_um, 0.0]]), angle_deg=angle, xy_um=(x, y), axis_um=axis)[0]
        return self.mechanics.evaluate(self._tips, crossing_now, self.sim.clock.now(), probes, post_at_um=post)

    def sensed_uN(self, gripper: str) -> float:
        """What a force sensor on ``gripper`` feels: the force on its jaws along the manipulator's +y
        (positive: the jaws pulled forward, in tension; negative: pushed back)."""
        a = np.radians(MOUNTS[gripper].heading_deg)
        return float(self.force_on(gripper) @ np.array([-np.sin(a), np.cos(a), 0.0]))

    def post_load_uN(self, axis_deg: float) -> float:
        """What the reference post's sensor of axis ``axis_deg`` (stage frame, in the glass plane) feels: the
        force the jaws press on the post along that axis."""
        a = np.radians(axis_deg)
        return float(self._mechanics_now(lambda m: m.post_force_uN) @ np.array([np.cos(a), np.sin(a), 0.0]))

    def force_on(self, gripper: str) -> np.ndarray:
        """The force (µN, stage frame) the sample exerts on the gripper's jaws now."""
        return self._mechanics_now(lambda m: m.forces.get(gripper, np.zeros(3))).copy()

    def _mechanics_now(self, read):
        """``read(mechanics)`` with the mechanics evaluated at the jaws' positions now (the tips read before the
        lock: see :meth:`_read_tips`)."""
        tips = self._read_tips()
        with self._lock:
            self._tips = tips
            self._update_bonds()
            return read(self.mechanics)

    def _scene_for_judging(self) -> FiberScene:
        present = self._lying()
        self._present_index = [k for k, _f in present]
        return FiberScene(fibers=tuple(f for _k, f in present), field_um=self.scene.field_um, debris=self.scene.debris)

    def _lying(self) -> list[tuple[int, object]]:
        """What lies on the glass now, as (the sample's fiber number, its model): each fiber not lifted or
        taken away where it lies now, a broken fiber's pieces each where its jaw holds it (unless that jaw
        has lifted it)."""
        out = []
        for k in range(len(self.scene.fibers)):
            if k in self.gone:
                continue
            if k in self.mechanics.broken_fibers:
                out += [(k, piece) for piece in self._pieces(k)]
            elif not self._lifted(k):
                out.append((k, self._moved(k)))
        return out

    def _pieces(self, k: int) -> list:
        """A broken fiber's two pieces as they lie: each moved with the jaw that holds it (or left where its
        jaw let it go); a piece its jaw has lifted is off the glass."""
        fiber, arcs = self.scene.fibers[k], self.mechanics.arcs[k]
        at = self.mechanics.broken_fibers[k].arc_um
        i = int(np.clip(np.searchsorted(arcs, at), 2, len(arcs) - 2))
        out = []
        for part, sl in enumerate((slice(0, i + 1), slice(i, None))):
            lo, hi = (arcs[0], arcs[i]) if part == 0 else (arcs[i], arcs[-1])
            holder = next((g for g in self._holders(k) if g.gripper in self.mechanics.holds
                           and lo <= self.mechanics.holds[g.gripper].arc_um <= hi), None)
            if holder is not None:
                if self._tips[holder.gripper][2] - holder.closed_tip_um[2] >= LIFT_UM:
                    continue  # hanging from its jaw, off the glass
                offset = self._pull_offset(holder)
                self.offsets[(k, part)] = offset
            else:
                offset = self.offsets.get((k, part))
            line = fiber.centerline_um[sl]
            if offset is not None:
                line = line + np.array([offset[0], offset[1], 0.0])
            out.append(replace(fiber, centerline_um=line, brightness=fiber.brightness[sl]))
        return out

    def _moved(self, k: int):
        fiber = self.scene.fibers[k]
        offset = self.offsets.get(k)
        if self._broken_secondary(k):
            for g in self._holders(k):
                offset = self._pull_offset(g)
        if offset is None or not np.any(offset):
            return fiber
        return replace(fiber, centerline_um=fiber.centerline_um + np.array([offset[0], offset[1], 0.0]))

    def visible_scene(self) -> FiberScene:
        """The sample as the cameras see it now."""
        tips = self._read_tips()  # before the lock: reading a channel takes its simulator's lock
        with self._lock:
            self._tips = tips
            self._update_bonds()
            for k in range(len(self.scene.fibers)):
                if k not in self.log.lifted and self._lifted(k):
                    self.log.lifted.append(k)
            present = self._lying()
            index = {k: i for i, (k, _f) in enumerate(present) if k not in self.mechanics.broken_fibers}
            bonds = tuple(replace(b, primary=index[b.primary], secondary=index[b.secondary])
                          for i, b in enumerate(self.scene.bonds)
                          if i not in self.broken and b.primary in index and b.secondary in index)
            return FiberScene(fibers=tuple(f for _k, f in present), field_um=self.scene.field_um,
                              bonds=bonds, debris=self.scene.debris)

    def holds(self, gripper: str) -> Verdict | None:
        """The verdict of the gripper's current grasp (None: not closed on anything)."""
        with self._lock:
            grip = self.grips.get(gripper)
            return None if grip is None else grip.verdict
