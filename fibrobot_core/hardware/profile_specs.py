"""What a rig profile describes, once read and checked: the controllers, the
axes on their channels, the keep-out zones, cameras, optics, gripper and
marker (frozen dataclasses; :mod:`.profile` reads them from TOML)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

from fibrobot_core.calibration.marker_pattern import MarkerPattern

AXIS_KINDS = ("linear", "rotary", "end-effector")  # end-effector: a gripper driven by voltage (no sensor)
#: FRM's direction codes (SmarAct MCS ASCII; HARDWARE.md): where the controller searches for the
#: reference mark first; without "abort" it turns at an end stop and searches the other way
REFERENCE_DIRECTIONS = {"forward": 0, "backward": 1, "forward-backward": 2, "backward-forward": 3,
                        "forward-abort": 4, "backward-abort": 5, "forward-backward-abort": 6,
                        "backward-forward-abort": 7}
LAYOUTS = ("stereo", "top")
MANIPULATORS = ("N", "S", "W")  # a manipulator is three linear axes M.x, M.y, M.z


def manipulator_names(axis_names: Iterable[str]) -> tuple[str, ...]:
    """The manipulators that ``axis_names`` make up: those with all three axes x, y, z."""
    names = set(axis_names)
    return tuple(m for m in MANIPULATORS if all(f"{m}.{a}" in names for a in "xyz"))


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    url: str  # serial port, socket://host:port, or "sim"
    baudrate: int = 115200
    timeout_s: float = 1.0
    sim_unit: int | None = None
    keep_alive_ms: int = 2000  # K: the controller stops every positioner after this long without a command (0: off)


@dataclass(frozen=True)
class AxisSpec:
    name: str  # e.g. "N.x", "gripper.N", "rotary"
    controller: str
    channel: int
    kind: str = "linear"
    direction: int = 1
    limits: tuple[float, float] = (-10_000.0, 10_000.0)  # µm, or degrees for rotary
    speed: float = 1000.0  # µm/s or deg/s
    # FRM's search direction, in the controller's terms (see REFERENCE_DIRECTIONS); "" = the default:
    # the one that moves a Z axis up first, forward then backward for the others
    reference: str = ""

    @property
    def reference_code(self) -> int:
        """FRM's direction code for this axis."""
        if self.reference:
            return REFERENCE_DIRECTIONS[self.reference]
        if self.name.endswith(".z") and self.direction == -1:
            return REFERENCE_DIRECTIONS["backward-forward"]  # the controller's backward is the axis's up
        return REFERENCE_DIRECTIONS["forward-backward"]


@dataclass(frozen=True)
class KeepOut:
    """A box no point of a manipulator may be commanded into, in its own frame (µm)."""

    manipulator: str
    low: tuple[float, float, float]
    high: tuple[float, float, float]

    def contains(self, p: tuple[float, float, float]) -> bool:
        return all(lo <= v <= hi for lo, v, hi in zip(self.low, p, self.high))


#: a camera's pixel formats (GenICam PFNC name -> significant bits): Mono12 12-bit data in 16-bit pixels,
#: aligned low; Mono12p packed on the wire, unpacked to 16-bit pixels by the driver
PIXEL_FORMATS = {"Mono8": 8, "Mono12": 12, "Mono12p": 12, "Mono16": 16}


@dataclass(frozen=True)
class SimulatedCameraSpec:
    """How a simulated camera renders (``[cameras.simulated]``): the flaws of a
    real camera behind crossed polarizers.  Grey levels are on the 8-bit scale
    at the nominal exposure (20 ms), 0 dB gain and full backlight; the
    defaults are SPEC 8's assumed camera flaws, about midway in its ranges
    (docs/hardware.md gives the reasoning per key).  ``pixel_format``: the
    camera's (``[[cameras]] pixel_format``, copied here).  ``ideal``: the ideal
    camera instead (a uniform dark background, constant Gaussian noise, no
    defects, brightness independent of the fiber's angle), for tests."""

    ideal: bool = False
    pixel_format: str = "Mono8"
    background_grey: float = 12.0  # light leaking through the crossed polarizers at the frame's centre
    leak_rise: float = 0.6  # the leak grows by this share towards the corners (oblique rays extinguish worse)
    backlight_gradient: float = 0.8  # the backlight from 1 - g/2 at the left edge to 1 + g/2 at the right
    vignetting_corner: float = 0.7  # the optics' transmission in the corners, relative to the centre
    read_noise_grey: float = 2.0  # at 0 dB
    full_well_e: float = 6000.0  # electrons at full scale at 0 dB (shot noise: sqrt(electrons))
    black_level_grey: float = 2.0  # the sensor's offset
    hot_pixel_fraction: float = 5e-4  # at the nominal exposure; their dark current grows with it
    dead_pixel_fraction: float = 5e-5
    dust_shadows: int = 8  # soft shadows of dust on the sensor window, 10-35 % deep, 15-60 px radius
    polarizer_floor: float = 0.25  # a fiber along a polarizer axis keeps this share of its 45-degree brightness
    polarizer_deg: float = 0.0  # the polarizer's axis in the image, from the u axis
    radial_distortion_px: float = 0.0  # the lens moves the image's corners this far along the radius (+ outwards)

    @property
    def significant_bits(self) -> int:
        return PIXEL_FORMATS[self.pixel_format]


IDEAL_CAMERA = SimulatedCameraSpec(ideal=True)


@dataclass(frozen=True)
class CameraSpec:
    """One camera: ``source`` "sim" (the simulated rig's), "genicam" (by
    ``serial``) or "replay" (``path``: an image folder or a video file);
    ``simulated``: how a simulated camera renders."""

    name: str
    source: str = "sim"
    serial: str = ""
    path: str = ""
    cti: str = ""  # GenTL producer (.cti) for genicam; default: $GENICAM_GENTL64_PATH's first .cti
    simulated: SimulatedCameraSpec = SimulatedCameraSpec()
    pixel_format: str = "Mono8"  # set on the camera at opening (PIXEL_FORMATS)


@dataclass(frozen=True)
class OpticsSpec:
    """The Navitar zoom and focus controller (``url``: a serial port or "sim")."""

    url: str = "sim"
    zoom_motor: int = 1
    zoom_steps: tuple[int, ...] = (0, 2000, 5000, 9000, 14000, 20000, 26000)  # assumed nominal table
    zoom_factors: tuple[float, ...] = (0.58, 0.8, 1.2, 2.0, 3.3, 5.0, 7.0)
    home: str = "auto"  # homing at opening: auto (the motors whose count reads 0), always, never
    home_timeout_s: float = 60.0


@dataclass(frozen=True)
class GripperSpec:
    model: str = "SG-1730-M"
    jaw_thickness_um: float = 250.0  # the jaws' extent along the fiber when grasping
    tip_width_um: float = 250.0
    # the jaws' grasping section along the fiber (SPEC 8: 200 µm on the SG-1730-M): the fiber inside it is
    # clamped, the free span of a held fiber starts at its edges
    grasp_length_um: float = 200.0
    max_opening_um: float = 1000.0
    # from the tracked marker dot to the jaw's tip, in the manipulator's frame: the
    # nominal value for when a calibration has not measured it (Fibrobot I's one camera cannot)
    marker_to_tip_um: tuple[float, float, float] | None = None
    max_hold_ms: int = 60000  # how long the controller holds a closed jaw where it met the fiber (MCS hold, ms)
    # a voltage gripper's calibration ([gripper.voltage]): openings (µm, increasing) and the MGOA values for them
    voltage_opening_um: tuple[float, ...] = ()
    voltage_value: tuple[int, ...] = ()


@dataclass(frozen=True)
class RigProfile:
    name: str
    controllers: tuple[ControllerSpec, ...]
    axes: tuple[AxisSpec, ...]
    keep_out: tuple[KeepOut, ...] = field(default=())
    layout: str = "stereo"  # "stereo": Fibrobot II's two tilted cameras; "top": Fibrobot I's one top camera
    cameras: tuple[CameraSpec, ...] = (CameraSpec("camera 1"), CameraSpec("camera 2"))
    optics: OpticsSpec | None = OpticsSpec()
    gripper: GripperSpec = GripperSpec()
    # the glass's height in each manipulator's frame (µm, the frame of its marker dot), measured
    # once by touching down; used when the calibration has no rotary axis (which lies on the glass)
    glass_z_um: dict = field(default_factory=dict)
    marker: MarkerPattern = MarkerPattern()
    # grippers driven by voltage on end-effector channels (axes of kind "end-effector": not positioners)
    end_effectors: tuple[AxisSpec, ...] = ()
    source: str = "built-in"  # where the profile was read from
    # "backlight", "calibration" -> the light's driver spec (profile_lights); a light left out has no driver
    lights: dict = field(default_factory=dict)
    # the order axes are referenced in: groups referenced one after the other, the axes of a group
    # together; () = the default order (see :func:`reference_order`)
    reference_groups: tuple[tuple[str, ...], ...] = ()
    # the manipulators' Z axes raised this much (µm, up) once their marks are found, before any other
    # axis is referenced: a mark may lie low enough for the jaws to reach what lies on the glass, and
    # a gripper's search closes its jaws ([referencing] raise_z_um; 0: left at the mark)
    reference_raise_z_um: float = 1000.0
    # the force sensors ([[force_sensors]]: profile_force.McsForceSpec, DaqForceSpec), in the profile's order
    force_sensors: tuple = ()
    # a reference force sensor on the stage carriage ([force_reference]: profile_reference.ForceReferenceSpec)
    force_reference: object = None

    def reference_order(self) -> tuple[tuple[str, ...], ...]:
        """The groups of axes referenced one after the other: the profile's ``[referencing] order``,
        then every axis it leaves out; by default the manipulators' Z axes first (the tips up, away
        from the glass), then their x and y, the grippers, the XY stage, the rotary stage."""
        names = [a.name for a in self.axes]
        groups = [tuple(g) for g in self.reference_groups]
        if not groups:
            rank = {"z": 0, "x": 1, "y": 1}
            def group_of(name: str) -> int:
                head, _, tail = name.partition(".")
                if head in MANIPULATORS:
                    return rank[tail]
                return {"gripper": 2, "stage": 3}.get(head, 4)
            groups = [tuple(n for n in names if group_of(n) == k) for k in range(5)]
        listed = {n for g in groups for n in g}
        rest = tuple(n for n in names if n not in listed)
        return tuple(g for g in (*groups, rest) if g)

    # where each manipulator's jaw points in the images, degrees from +u towards +v ([marker]
    # jaw_heading_deg): what orients a full dot grid (SPEC 1's layout by default)
    jaw_heading_deg: dict = field(default_factory=lambda: {"N": 90.0, "S": -90.0, "W": 0.0})

    def jaw_heading(self, manipulator: str) -> float | None:
        """The way ``manipulator``'s jaw points in the images (None: not known)."""
        value = self.jaw_heading_deg.get(manipulator)
        return None if value is None else float(value)

    @property
    def simulated(self) -> bool:
        """Every device of the profile is the built-in simulator's."""
        return (all(c.url == "sim" for c in self.controllers) and all(c.source == "sim" for c in self.cameras)
                and (self.optics is None or self.optics.url == "sim")
                and all(light.simulated for light in self.lights.values())
                and all(s.is_simulated for s in self.force_sensors if s.kind == "daq"))

    @property
    def partly_simulated(self) -> bool:
        return (any(c.url == "sim" for c in self.controllers) or any(c.source == "sim" for c in self.cameras)
                or (self.optics is not None and self.optics.url == "sim")
                or any(light.simulated for light in self.lights.values())
                or any(s.is_simulated for s in self.force_sensors if s.kind == "daq"))

    @property
    def manipulators(self) -> tuple[str, ...]:
        return manipulator_names(a.name for a in self.axes)

    def axis(self, name: str) -> AxisSpec:
        for a in self.axes:
            if a.name == name:
                return a
        raise KeyError(name)
