"""The glass slide under the jaws: an obstacle on each manipulator's Z
positioner. A jaw's tip lowered onto the glass stops there (the closed-loop
positioner stays in contact and keeps driving,
:class:`~fibrobot_core.sim.mcs_simulator.SimChannel`'s obstacle hook), as a
real tip on the slide does. Where the glass is comes from the simulator's own
geometry only: each manipulator's mount (:mod:`fibrobot_core.sim.mounts`), the
marker-to-tip offset, the Z channel's true position (from its reference mark,
whether or not it is referenced yet) and the glass's height in the stage frame
(``z_um``; None: the glass taken away, nothing under the tips).
"""

from __future__ import annotations

from fibrobot_core.sim.mounts import MARKER_TO_TIP_UM, MOUNTS


class Glass:
    """The slide's top face at stage height ``z_um`` (the stage frame's z = 0 by construction),
    in the way of every manipulator's tip on its Z channel."""

    def __init__(self, z_um: float | None = 0.0):
        self.z_um = z_um
        self._channels: dict[str, tuple[object, int]] = {}  # manipulator -> (SimChannel, axis direction)

    def install(self, devices, axis_specs: dict) -> None:
        """On the Z channel of every mounted manipulator of ``devices`` (a SimulatedDevices)."""
        for name in MOUNTS:
            spec = axis_specs.get(f"{name}.z")
            if spec is None or spec.controller not in devices.units:
                continue
            channel = devices.units[spec.controller].channels[spec.channel]
            self._channels[name] = (channel, spec.direction)
            channel.obstacle = self._obstacle(name, channel, spec.direction)

    def contact_z_um(self, manipulator: str) -> float | None:
        """The manipulator's z position (its frame, µm) at which its tip touches the glass (the truth)."""
        if self.z_um is None:
            return None
        return float(self.z_um - MOUNTS[manipulator].origin_um[2] - MARKER_TO_TIP_UM[2])

    def _obstacle(self, name: str, channel, direction: int):
        def tip_z(phys_nm: float) -> float:
            z_um = direction * (phys_nm - channel.mark) / 1000.0  # from the mark: the physical frame
            return MOUNTS[name].origin_um[2] + z_um + MARKER_TO_TIP_UM[2]

        def obstacle(from_phys: float, to_phys: float) -> float | None:
            if self.z_um is None:
                return None
            if tip_z(from_phys) >= self.z_um - 1e-6 and tip_z(to_phys) < self.z_um:
                contact = self.contact_z_um(name)
                return channel.mark + direction * contact * 1000.0
            return None

        return obstacle
