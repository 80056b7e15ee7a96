"""Referencing: finding each positioner's reference mark after power-up.

A SmarAct MCS powers up not knowing where its positioners are: positions
read 0 wherever they stand and every absolute move is refused until ``FRM``
has found the reference mark (HARDWARE.md).  :func:`reference_axes` runs it
in the rig profile's order -- groups one after the other, the axes of a group
together; by default the manipulators' Z axes first, each searching upward
first, so that the tips leave the glass before anything moves sideways -- in
each axis's own search direction (``reference`` in the profile), and checks
that each channel knows its position afterwards (``GPPK``).  The Z axes are
then raised by the profile's ``[referencing] raise_z_um`` (1000 µm) before
the next group: a mark can lie within reach of what stands on the glass (the
simulated rig's lies 150 µm above it, below an arched fiber's top), and a
gripper's search closes its jaws.  With auto-zero
the mark reads 0: positions after referencing are absolute, the same after
every referencing, so calibrations stay valid across power cycles.

While the marks are searched for, positions are unknown and the keep-out
zones cannot be checked: the front ends warn before they start.  ``check``
is called at every poll and raises to stop (the station's stop latch): the
group's axes are stopped and the error passes on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from fibrobot_core.errors import DeviceError, NotReferenced, ParameterError
from fibrobot_core.hardware.axes import POLL_S
from fibrobot_core.hardware.profile_specs import MANIPULATORS

SEARCHING = 7  # GS status: finding the reference mark
SEARCH_SPANS = 8  # a two-way search sweeps up to about this many times the soft-limit span (doubling)
TIMEOUT_MARGIN_S = 10.0
HOLD_MS = 60_000  # the position held after the mark is found, as after a move


@dataclass(frozen=True)
class AxisReference:
    """One axis after referencing: whether its controller knows its position, and where it is
    (µm, or degrees for the rotary stage)."""

    axis: str
    referenced: bool
    position: float


def unreferenced_axes(rig) -> list[str]:
    """The axes whose controller does not know their position (asked now, ``GPPK``)."""
    return [name for name, axis in rig.axes.items() if not axis.controller.is_referenced(axis.channel)]


def manipulator_referenced(rig, manipulator: str) -> bool:
    """The manipulator's three axes know their absolute positions (asked now)."""
    m = rig.manipulators[manipulator]
    return all(a.controller.is_referenced(a.channel) for a in (m.x, m.y, m.z))


def refuse_unreferenced(rig, manipulator: str, what: str) -> None:
    """:class:`NotReferenced` naming what cannot be done while ``manipulator``'s positions are unknown."""
    if not manipulator_referenced(rig, manipulator):
        raise NotReferenced(f"{what}: {manipulator}'s axes are not referenced (positions unknown since power-up): "
                            "reference the rig first (Rig > Reference, or fibrobot reference)")


def reference_plan(rig, axes: list[str] | None = None) -> list[tuple[str, ...]]:
    """The groups :func:`reference_axes` would reference, in order (``axes``: only these; None: all)."""
    wanted = set(rig.axes) if axes is None else set(axes)
    unknown = sorted(wanted - set(rig.axes))
    if unknown:
        raise ParameterError(f"no such axis {', '.join(unknown)}: the rig's axes are {', '.join(rig.axes)}")
    return [g for g in (tuple(n for n in group if n in wanted) for group in rig.profile.reference_order()) if g]


def reference_axes(rig, axes: list[str] | None = None, *, check: Callable[[], None] | None = None,
                   on_group: Callable[[tuple[str, ...], int, int], None] | None = None) -> list[AxisReference]:
    """Find the reference marks of ``axes`` (None: every axis) in the profile's order; returns each
    axis's state after.  ``on_group(names, index, total)`` before each group.  Raises
    :class:`DeviceError` naming an axis whose mark was not found."""
    plan = reference_plan(rig, axes)
    out: list[AxisReference] = []
    for k, group in enumerate(plan):
        if on_group is not None:
            on_group(group, k, len(plan))
        found = _reference_group(rig, group, check)
        raised = _raise_tips(rig, [r.axis for r in found if _is_manipulator_z(r.axis)], check)
        out.extend(AxisReference(r.axis, r.referenced, raised.get(r.axis, r.position)) for r in found)
    return out


def _is_manipulator_z(name: str) -> bool:
    head, _, tail = name.partition(".")
    return head in MANIPULATORS and tail == "z"


def _raise_tips(rig, z_axes: list[str], check) -> dict[str, float]:
    """Raise the Z axes just referenced by the profile's ``raise_z_um`` (up to their soft limits), all
    together: a mark may lie low enough for the jaws to reach the fibers on the glass, and the grippers'
    own searches close the jaws.  Their positions after (µm)."""
    lift = rig.profile.reference_raise_z_um
    if lift <= 0 or not z_axes:
        return {}
    moves = []
    try:
        for name in z_axes:
            axis = rig.axes[name]
            here = axis.position()
            target = min(here + lift, axis.limits.high)
            if target > here:
                moves.append(axis.move_to(target, current=here))
        for move in moves:
            move.wait(check=check)
    except BaseException:
        for name in z_axes:
            try:
                rig.axes[name].stop()
            except DeviceError:
                pass
        raise
    return {name: rig.axes[name].position() for name in z_axes}


def _reference_group(rig, group: tuple[str, ...], check) -> list[AxisReference]:
    specs = {name: rig.profile.axis(name) for name in group}
    started = []
    try:
        for name in group:
            axis = rig.axes[name]
            axis.controller.find_reference(axis.channel, specs[name].reference_code, HOLD_MS, True)
            started.append(name)
        timeout = max(_timeout_s(rig.axes[n]) for n in group)
        deadline = rig.clock.now() + timeout
        waiting = list(group)
        while waiting:
            if check is not None:
                check()
            waiting = [n for n in waiting if rig.axes[n].controller.status(rig.axes[n].channel) == SEARCHING]
            if not waiting:
                break
            if rig.clock.now() >= deadline:
                raise DeviceError(f"{', '.join(waiting)}: the reference mark was not found within {timeout:.0f} s; "
                                  "the axes were stopped: check that nothing blocks their travel and the "
                                  "positioners' cables, then reference again")
            rig.clock.sleep(POLL_S)
    except BaseException:
        for name in started:
            try:
                rig.axes[name].stop()
            except DeviceError:
                pass  # the others are stopped whatever this one answers
        raise
    out = []
    for name in group:
        axis = rig.axes[name]
        known = axis.controller.is_referenced(axis.channel)
        position = axis.position()
        if not known:
            raise DeviceError(f"{name}: the controller did not find the reference mark (the search ended at "
                              f"{position:g} {axis.unit}, at an end stop?): check the axis's reference direction "
                              f"in the rig profile (axes.\"{name}\".reference) and its travel, then reference again")
        out.append(AxisReference(name, True, position))
    return out


def _timeout_s(axis) -> float:
    low, high = axis.limits.low, axis.limits.high
    span = 360.0 if axis.unit == "deg" else (high - low)
    return SEARCH_SPANS * span / axis.speed + TIMEOUT_MARGIN_S
