"""Supervised mode: the operator accepts, rejects or overrides each target.

A sequence in supervised mode stops before its first motion and hands a
:class:`~fibrobot_core.automation.sequence.Proposal` to its supervisor,
which returns a :class:`~fibrobot_core.automation.sequence.Decision`.

Overrides (:class:`OverrideSession`): a grasp point set by hand

- in pixels of either camera view: snapped to the target's skeleton as
  that view sees it (the 3D centerline projected into the view); the
  point's partner in the other view comes with it, since the centerline
  was triangulated from the views' correspondences;
- or directly in 3D (µm, the analysis frame): kept as given, with a
  warning when it is off the centerline.

Every moved point is checked again against the rules (ending, distance
between the points, the grippers' clearance of each other, straightness;
a bond's distances from the bond point; the grippers' order after the
stage's turn: N north of S, a bond between them, W's point west of the
bond), and each failed rule is a warning.  A decision with warnings is
refused unless forced; forced points are marked.  The order cannot be
forced: N works from the north, S from the south and W from the west, so
points in the wrong order would have the grippers cross (the cycle would
hand each point to the gripper on its side, not to the one the operator
named).  Every override is returned with its displacement in µm for the
event log and the measurement record.
"""

from __future__ import annotations

import queue
import sys
from dataclasses import dataclass, field

import numpy as np

from fibrobot_core.automation.cycle_geometry import stage_turn_deg, turn_points
from fibrobot_core.automation.motion import MotionParams
from fibrobot_core.automation.sequence import Decision, Proposal
from fibrobot_core.automation.targets import project_to_view
from fibrobot_core.errors import BadInputError
from fibrobot_core.stereo.curves import arc_length


class OverrideRefused(BadInputError):
    """The overridden points break rules and were not forced."""


#: the warnings of the grippers' order begin so (a rule that forcing does not lift)
ORDER_RULE = "order:"


@dataclass
class OverrideRules:
    e_min_um: float = 200.0  # fiber from each grasp point to its end (SPEC 4)
    l_min_um: float = 400.0  # fiber between the two points
    min_separation_um: float = 300.0  # the two grippers' bodies (2 x MotionParams.body_radius_um)
    straightness_deg: float = 30.0  # the fiber at each point within this of the grasp line
    d_p_um: float = 100.0  # bonds (Table V): primary points from the bond
    d_s_um: float = 350.0  # ... the secondary point from the bond
    off_curve_um: float = 30.0  # a 3D point this far from the centerline is off the fiber
    tolerance_um: float = 5.0  # lengths re-measured here on the 3D centerline: what they may fall short by


@dataclass
class OverrideRecord:
    gripper: str
    before_um: list[float]
    after_um: list[float]
    displacement_um: float
    source: str  # "view 1 (u, v)" or "3D"
    warnings: list[str] = field(default_factory=list)
    forced: bool = False

    def to_dict(self) -> dict:
        return {"gripper": self.gripper, "before_um": self.before_um, "after_um": self.after_um,
                "displacement_um": round(self.displacement_um, 3), "source": self.source,
                "warnings": list(self.warnings), "forced": self.forced}


class OverrideSession:
    """Overrides of one proposal (``frames``: the rig's calibrated frames)."""

    def __init__(self, proposal: Proposal, frames, rules: OverrideRules | None = None,
                 params: MotionParams | None = None):
        self.proposal, self.frames = proposal, frames
        self.rules = rules or OverrideRules()
        self.params = params or MotionParams()  # the cycle's: its stage turn is predicted with them
        self.original = {g: np.asarray(p, dtype=float).copy() for g, p in proposal.points_um.items()}
        self.points = {g: p.copy() for g, p in self.original.items()}
        self.sources: dict[str, str] = {}

    def _curve_for(self, gripper: str) -> np.ndarray:
        c = self.proposal.candidate
        return c.secondary_um if (c.kind == "bond" and gripper == "W") else c.centerline_um

    def move(self, gripper: str, *, view: int | None = None, uv_px=None, point_um=None) -> list[str]:
        """Set ``gripper``'s point; returns the warnings of the points as they now are."""
        if gripper not in self.points:
            raise BadInputError(f"no grasp point of gripper {gripper!r} in this proposal "
                                f"(it has {', '.join(self.points)})")
        curve = self._curve_for(gripper)
        if point_um is not None:
            p = np.asarray(point_um, dtype=float)
            if p.shape != (3,) or not np.all(np.isfinite(p)):
                raise BadInputError(f"a 3D grasp point is [x, y, z] in µm, got {point_um!r}")
            self.points[gripper] = p
            self.sources[gripper] = "3D"
        elif uv_px is not None and view is not None:
            n_views = len(self.frames["N"].matrices)
            if not 0 <= view < n_views:
                raise BadInputError(f"view must be 0 .. {n_views - 1}, got {view}")
            uv = np.asarray(uv_px, dtype=float)
            projected = project_to_view(self.frames, "N", curve, view)
            k = int(np.argmin(np.linalg.norm(projected - uv, axis=1)))
            self.points[gripper] = curve[k].copy()
            self.sources[gripper] = f"view {view + 1} ({uv[0]:.1f}, {uv[1]:.1f})"
        else:
            raise BadInputError("an override needs view and uv_px (a pixel in a camera view) or point_um (3D)")
        return self.warnings()

    def reset(self) -> None:
        self.points = {g: p.copy() for g, p in self.original.items()}
        self.sources.clear()

    def warnings(self) -> list[str]:
        r, c, out = self.rules, self.proposal.candidate, []
        for g, p in self.points.items():
            curve = self._curve_for(g)
            d = np.linalg.norm(curve - p, axis=1)
            if d.min() > r.off_curve_um:
                out.append(f"{g}: {d.min():.0f} µm off the fiber (more than {r.off_curve_um:g})")
        if c.kind == "fiber":
            a, b = self.points["N"], self.points["S"]
            s = arc_length(c.centerline_um[:, :2])
            ka, kb = (int(np.argmin(np.linalg.norm(c.centerline_um - q, axis=1))) for q in (a, b))
            for g, k in (("N", ka), ("S", kb)):
                ending = min(s[k], s[-1] - s[k])
                if ending < r.e_min_um - r.tolerance_um:
                    out.append(f"{g}: ending {ending:.0f} µm (at least {r.e_min_um:g})")
            if abs(s[ka] - s[kb]) < r.l_min_um - r.tolerance_um:
                out.append(f"fiber between the points {abs(s[ka] - s[kb]):.0f} µm (at least {r.l_min_um:g})")
            line = b[:2] - a[:2]
            for g, k in (("N", ka), ("S", kb)):
                t = _section(c.centerline_um, k)
                ang = _axial_angle(t, line)
                if ang > r.straightness_deg:
                    out.append(f"{g}: the fiber runs {ang:.0f} degrees off the grasp line "
                               f"(at most {r.straightness_deg:g})")
        else:
            bp = c.bond_point_um
            for g in ("N", "S"):
                if np.linalg.norm((self.points[g] - bp)[:2]) < r.d_p_um:
                    out.append(f"{g}: {np.linalg.norm((self.points[g] - bp)[:2]):.0f} µm from the bond "
                               f"(at least {r.d_p_um:g})")
            if np.linalg.norm((self.points["W"] - bp)[:2]) < r.d_s_um:
                out.append(f"W: {np.linalg.norm((self.points['W'] - bp)[:2]):.0f} µm from the bond "
                           f"(at least {r.d_s_um:g})")
        names = list(self.points)
        for i, g in enumerate(names):
            for h in names[i + 1:]:
                sep = float(np.linalg.norm((self.points[g] - self.points[h])[:2]))
                if sep < r.min_separation_um:
                    out.append(f"{g} and {h} only {sep:.0f} µm apart (at least {r.min_separation_um:g})")
        return out + self._order_warnings()

    def after_turn(self) -> dict[str, np.ndarray] | None:
        """The points where the cycle's stage turn will put them (the analysis frame), by gripper, and a
        bond's bond point as ``"bond"``; None when the points give no line to turn along.  The turn is
        the cycle's (:func:`~fibrobot_core.automation.cycle_geometry.stage_turn_deg` on these points),
        about the calibrated rotary axis, or about the vertical through the points without one."""
        c = self.proposal.candidate
        kind = "bond" if c.kind == "bond" else "fiber"
        names = ["N", "S", "W"] if kind == "bond" else ["N", "S"]
        if any(g not in self.points for g in names):
            return None
        pts = [self.points[g] for g in names]
        try:
            angle = stage_turn_deg(self.frames, self.params, kind, c, pts)
        except BadInputError:  # the points coincide: the separation rule says so
            return None
        if kind == "bond":
            names, pts = [*names, "bond"], [*pts, np.asarray(c.bond_point_um, dtype=float)]
        return dict(zip(names, turn_points(self.frames, angle, np.vstack(pts))))

    def _order_warnings(self) -> list[str]:
        """N north of S after the turn (north: smaller y), a bond's bond point between them, W's point
        west of the bond (smaller x)."""
        after = self.after_turn()
        if after is None:
            return []
        out = []
        n_y, s_y = after["N"][1], after["S"][1]
        if n_y > s_y:
            out.append(f"{ORDER_RULE} after the stage's turn N's point would lie {n_y - s_y:.0f} µm south of S's "
                       "(N works from the north, S from the south: they would cross)")
        if "bond" in after:
            b = after["bond"]
            if n_y <= s_y and not n_y < b[1] < s_y:
                side = "north" if b[1] <= n_y else "south"
                out.append(f"{ORDER_RULE} after the stage's turn the bond would lie {side} of both N's and S's "
                           "points, not between them (one primary point each side of the bond)")
            if after["W"][0] > b[0]:
                out.append(f"{ORDER_RULE} after the stage's turn W's point would lie {after['W'][0] - b[0]:.0f} µm "
                           "east of the bond (W works from the west)")
        return out

    def decision(self, *, force: bool = False) -> Decision:
        """The override decision; refused (:class:`OverrideRefused`) with warnings unless ``force``."""
        warnings = self.warnings()
        order = [w for w in warnings if w.startswith(ORDER_RULE)]
        if order and force:
            raise OverrideRefused("the grippers' order cannot be forced: " + "; ".join(order)
                                  + " -- move the points so that N is north of S")
        if warnings and not force:
            raise OverrideRefused("the overridden grasp points break rules: " + "; ".join(warnings)
                                  + " -- move them, or force them")
        records = []
        for g, p in self.points.items():
            moved = float(np.linalg.norm(p - self.original[g]))
            if g in self.sources or moved > 1e-9:
                mine = [w for w in warnings if w.startswith(f"{g}:") or f"{g} and" in w or f"and {g}" in w
                        or w.startswith("fiber between")]
                records.append(OverrideRecord(g, np.round(self.original[g], 2).tolist(), np.round(p, 2).tolist(),
                                              moved, self.sources.get(g, "3D"), mine, bool(warnings)).to_dict())
        return Decision("override", {g: p.copy() for g, p in self.points.items()}, records)


def _section(curve: np.ndarray, k: int, half_um: float = 100.0) -> np.ndarray:
    """The chord of the grasping section (+-``half_um`` of arc) around point ``k``."""
    s = arc_length(curve[:, :2])
    a = int(np.searchsorted(s, s[k] - half_um))
    b = min(len(curve) - 1, int(np.searchsorted(s, s[k] + half_um)))
    return curve[b, :2] - curve[min(a, b), :2]


def _axial_angle(u: np.ndarray, v: np.ndarray) -> float:
    c = abs(float(u @ v)) / max(float(np.linalg.norm(u) * np.linalg.norm(v)), 1e-12)
    return float(np.degrees(np.arccos(np.clip(c, 0.0, 1.0))))


class QueueSupervisor:
    """A supervisor another thread answers (the GUI): the sequence waits for
    :meth:`submit`, passing its control's checkpoint so that abort still works."""

    def __init__(self, control=None):
        self.control = control
        self._answers: queue.Queue = queue.Queue()
        self.pending: Proposal | None = None

    def __call__(self, proposal: Proposal) -> Decision:
        self.pending = proposal
        try:
            while True:
                try:
                    return self._answers.get(timeout=0.05)
                except queue.Empty:
                    if self.control is not None:
                        self.control.checkpoint()
        finally:
            self.pending = None

    def submit(self, decision: Decision) -> None:
        self._answers.put(decision)


class TerminalSupervisor:
    """Supervised mode on a terminal: each proposal printed, the answer read
    from a line: ``accept``, ``reject``, ``override G X Y Z`` (3D, µm),
    ``override G view K U V`` (a pixel of view K = 1, 2), then ``force`` to
    use points that break rules."""

    def __init__(self, frames, stdin=None, out=None):
        self.frames, self.stdin, self.out = frames, stdin or sys.stdin, out or sys.stderr

    def __call__(self, proposal: Proposal) -> Decision:
        session = OverrideSession(proposal, self.frames)
        say = lambda text: print(text, file=self.out, flush=True)  # noqa: E731
        c = proposal.candidate
        say(f"proposed {c.kind} {c.entry['id']} (length {c.length_um:.0f} µm): " + ", ".join(
            f"{g} at {np.round(p, 1).tolist()} µm" for g, p in proposal.points_um.items()))
        changed = False
        while True:
            say("accept | reject | override G X Y Z | override G view K U V | force ?")
            line = self.stdin.readline()
            if not line:
                return Decision("reject")
            words = line.split()
            try:
                if not words:
                    continue
                if words[0] == "accept":
                    return session.decision() if changed else Decision("accept")
                if words[0] == "reject":
                    return Decision("reject")
                if words[0] == "force":
                    return session.decision(force=True)
                if words[0] == "override" and len(words) == 5:
                    warnings = session.move(words[1], point_um=[float(w) for w in words[2:5]])
                elif words[0] == "override" and len(words) == 6 and words[2] == "view":
                    warnings = session.move(words[1], view=int(words[3]) - 1, uv_px=[float(words[4]), float(words[5])])
                else:
                    say(f"not understood: {line.strip()!r}")
                    continue
                changed = True
                say("moved; " + ("; ".join(warnings) if warnings else "all rules pass"))
            except (ValueError, BadInputError) as exc:
                say(f"refused: {exc}")
