"""The simulated bench put together: the rig (real drivers talking to
simulated controllers and optics), a generated scene on the sample stage,
the cameras of the profile's layout (Fibrobot II's two tilted views or
Fibrobot I's top view), the lights, and the grippers' jaw markers following
the manipulators.

Each manipulator has its own frame; where it sits in the stage frame is the
simulator's secret (:mod:`fibrobot_core.sim.mounts`), which calibration has
to find.  The designated marker dot is at the manipulator's position; the
jaw's tip is ``MARKER_TO_TIP_UM`` from it (SPEC 2).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from fibrobot_core.errors import DeviceError, ParameterError
from fibrobot_core.hardware.profile import RigProfile, load_profile
from fibrobot_core.sim.camera import SimCamera
from fibrobot_core.sim.devices import SimulatedDevices
from fibrobot_core.sim.dry_scene import random_dry_scene
from fibrobot_core.sim.glass import Glass
from fibrobot_core.sim.handling import HandlingModel
from fibrobot_core.sim.markers import JawMarker
from fibrobot_core.sim.mounts import JAW_MIDDLE_FROM_DOT_UM, MARKER_TO_TIP_UM, MOUNTS
from fibrobot_core.sim.optics import DEFAULT_FOCUS, FocusModel, PinholeCamera, fibrobot2_cameras, looking_down
from fibrobot_core.sim.render import DEFAULT_RENDER
from fibrobot_core.sim.scene import FiberScene, random_fiber_scene

IMAGE_SHAPE = (2056, 2452)  # Manta G-504B rows, columns
SAMPLE_HEIGHT_UM = 50.0  # where the blur model takes the sample to be: fibers lie 10-200 µm up (assumed)
#: the jaw's tip this far above the glass in the middle of a calibration grid (the deepest grid, 300 µm,
#: keeps it 50 µm off the slide, which stops a tip lowered onto it)
CALIBRATION_TIP_HEIGHT_UM = 200.0

class SimulatedRig:
    """The whole simulated bench for a rig profile (default: Fibrobot II).

    ``layout = "stereo"`` gives the two tilted cameras and, without a
    ``scene``, a dry sample (curly lifted fibers, bonds, debris);
    ``layout = "top"`` (Fibrobot I) one camera looking straight down and wet,
    planar fibers.  The optics start at ``zoom``,
    in focus at ``SAMPLE_HEIGHT_UM``; the cameras follow later zoom and focus changes made through the
    Navitar driver (scale, and defocus blur from :data:`DEFAULT_FOCUS`).
    """

    def __init__(self, *, profile: RigProfile | str | Path | None = None, scene: FiberScene | None = None,
                 clock=None, zoom: float = 2.0, seed: int = 0, focus: FocusModel = DEFAULT_FOCUS,
                 reference: bool = True, force_calibrations=None):
        profile = profile if isinstance(profile, RigProfile) else load_profile(profile)
        if profile.optics is None:
            raise ParameterError(f"rig profile {profile.source}: the simulated rig needs [optics] (motorized zoom)")
        self.profile = profile
        # the simulated units behind the real drivers, powered up unreferenced (``reference``: referenced now)
        self.devices = SimulatedDevices.open(profile, clock=clock, reference=reference,
                                             force_calibrations=force_calibrations)
        self.rig = self.devices.rig
        self._axis_specs = {spec.name: spec for spec in profile.axes}
        self.clock = self.rig.clock
        self.focus = focus
        self.glass = Glass()  # the slide under the tips: a jaw lowered onto it stops there
        self.glass.install(self.devices, self._axis_specs)
        try:
            self._optics_ready(zoom)
        except BaseException:
            self.devices.close()
            raise
        top = profile.layout == "top"
        if scene is None:
            scene = (random_fiber_scene(seed, n_fibers=12, field_um=(4000.0, 3400.0), length_um=(800.0, 2600.0),
                                        min_gap_um=150.0) if top else random_dry_scene(seed))
        self.scene = scene
        self.handling = HandlingModel(self, scene, seed=seed)
        for spec in profile.force_sensors:  # each sensor on a gripper feels what the sample does to its jaws
            if spec.attached_to in MOUNTS and spec.name in self.devices.force_devices:
                self.devices.set_force_load(spec.name, lambda g=spec.attached_to: self.handling.sensed_uN(g))
        reference = profile.force_reference  # the reference post's sensors feel what the jaws press on it
        for name, axis_deg in zip(reference.sensors if reference else (), reference.simulated.axes_deg if reference
                                  else ()):
            if name in self.devices.force_devices:
                self.devices.set_force_load(name, lambda a=axis_deg: self.handling.post_load_uN(a))
        self.field_centre_um = (scene.field_um[0] / 2, scene.field_um[1] / 2, 0.0)
        self._reference_um_per_px = self.um_per_px
        if top:
            rng = np.random.default_rng(seed)
            self._base_geometry = (looking_down(um_per_px=self._reference_um_per_px, image_shape=IMAGE_SHAPE,
                                                look_at_um=self.field_centre_um,
                                                misalign_deg=tuple(rng.normal(0.0, 0.5, 3))),)
        else:
            self._base_geometry = fibrobot2_cameras(um_per_px=self._reference_um_per_px, image_shape=IMAGE_SHAPE,
                                                    look_at_um=self.field_centre_um, seed=seed)
        # each camera's lens distortion, its profile's (the ideal camera's included: a property of the optics)
        self._base_geometry = tuple(replace(g, distortion_px=spec.simulated.radial_distortion_px)
                                    for g, spec in zip(self._base_geometry, profile.cameras))
        self._zoom_cache: tuple[float, tuple[PinholeCamera, ...]] | None = None
        self.set_marker_noise(0.0)
        self.pattern = profile.marker
        self.cameras = [
            SimCamera(spec.name, self._visible_scene, clock=self.clock, um_per_px=lambda: self.um_per_px,
                      geometry=(lambda k=k: self.geometry[k]), stage=self._stage_pose,
                      axis_um=self.field_centre_um[:2], markers=self.markers,
                      calibration_light=lambda: self.light_level("calibration") > 0,
                      backlight=lambda: self.light_level("backlight") > 0,
                      backlight_level=lambda: self.light_level("backlight"),
                      blur_sigma_px=self.blur_sigma_px,
                      marker_offset_px=self._marker_offset, seed=seed + k, serial=self.camera_serial(k),
                      sensor=spec.simulated)
            for k, spec in enumerate(profile.cameras)
        ]
        self.rig.backlight.set_intensity_percent(100.0)

    sample_present = True  # False while the operator has taken the sample off the stage

    def light_level(self, key: str) -> float:
        """The share of full light light ``key`` ("backlight", "calibration") gives: its simulated
        device's physical output, or, for a light without a driver, what the rig was asked."""
        level = self.devices.light_level(key)
        if level is None:
            light = self.rig.backlight if key == "backlight" else self.rig.calibration_light
            level = light.intensity_percent / 100.0
        return level

    def _visible_scene(self) -> FiberScene:
        """What lies in view: the sample, or nothing but the glass while it is taken away."""
        if not self.sample_present:
            return FiberScene(fibers=(), field_um=self.scene.field_um)
        return self.handling.visible_scene()

    def take_sample_away(self, away: bool = True) -> None:
        """The simulator's operator lifts the sample off the stage (``away``) or puts it back, as for
        the imaging setup's backlight frame: the cameras see the bare glass meanwhile."""
        self.sample_present = not away

    def camera_serial(self, k: int) -> str:
        """Camera ``k``'s serial number: the simulated device's own, from where it sits (SIM-TOP looking
        down, SIM-WEST and SIM-EAST facing each other), whatever the profile calls it."""
        if len(self._base_geometry) == 1:
            return "SIM-TOP"
        east = self._base_geometry[k].centre_um[0] > self.field_centre_um[0]
        return "SIM-EAST" if east else "SIM-WEST"

    def _optics_ready(self, zoom: float) -> None:
        optics = self.rig.optics
        optics.set_zoom(zoom)
        optics.move_focus(self.focus.steps_for_plane(SAMPLE_HEIGHT_UM))
        self._optics_settle()

    def focus_sample(self) -> None:
        """The optics focused on the sample plane (``SAMPLE_HEIGHT_UM``), settled."""
        self.rig.optics.move_focus(self.focus.steps_for_plane(SAMPLE_HEIGHT_UM))
        self._optics_settle()

    def _optics_settle(self) -> None:
        optics = self.rig.optics
        for _ in range(1000):
            if optics.navitar.is_idle(1) and optics.navitar.is_idle(2):
                return
            self.clock.sleep(0.01)
        raise DeviceError("simulated optics did not settle")

    def _true_steps(self, motor: int) -> float:
        """Where an optics motor truly is (the simulated controller's physical position: an unhomed
        motor's count says otherwise); the driver's reading for optics that are not simulated."""
        sim = self.devices.optics
        if sim is None:
            return float(self.rig.optics.navitar.position(motor))
        return sim.physical_steps(motor)

    @property
    def um_per_px(self) -> float:
        """The pixel footprint on the sample at the optics' true zoom."""
        navitar = self.rig.optics.navitar
        return navitar.table.um_per_px(self._true_steps(navitar.zoom_motor))

    @property
    def geometry(self) -> tuple[PinholeCamera, ...]:
        """Each camera's true projection at the current zoom (the simulator's secret)."""
        um_per_px = self.um_per_px
        if self._zoom_cache is None or self._zoom_cache[0] != um_per_px:
            factor = self._reference_um_per_px / um_per_px
            self._zoom_cache = (um_per_px, tuple(g.zoomed(factor) for g in self._base_geometry))
        return self._zoom_cache[1]

    def blur_sigma_px(self, z_um: float | None = None) -> float:
        """The optics' blur now for an object at height ``z_um`` (stage frame;
        None: the sample, taken at ``SAMPLE_HEIGHT_UM``): the PSF and, out of
        focus, defocus."""
        navitar = self.rig.optics.navitar
        um_per_px = self.um_per_px
        zoom = navitar.table.zoom_at(self._true_steps(navitar.zoom_motor))
        defocus_um = self.focus.blur_sigma_um(zoom=zoom, focus_steps=self._true_steps(navitar.focus_motor),
                                              object_z_um=SAMPLE_HEIGHT_UM if z_um is None else z_um)
        return float(np.hypot(DEFAULT_RENDER.psf_sigma_px, defocus_um / um_per_px))

    def set_marker_noise(self, sigma_px: float = 0.0, outlier_fraction: float = 0.0, *,
                         outlier_px: tuple[float, float] = (3.0, 20.0), seed: int = 0) -> None:
        """Shift the rendered jaw markers per frame and view by Gaussian noise
        of ``sigma_px`` per axis, and a fraction of the frames by a wrong
        offset of ``outlier_px`` (as a misdetected or vibrating marker would
        be): what calibration must cope with."""
        self._marker_rng = np.random.default_rng(seed)
        self._marker_noise = (float(sigma_px), float(outlier_fraction), outlier_px)

    def _marker_offset(self) -> np.ndarray:
        sigma, fraction, (lo, hi) = self._marker_noise
        rng = self._marker_rng
        offset = rng.normal(0.0, sigma, 2) if sigma > 0 else np.zeros(2)
        if fraction > 0 and rng.random() < fraction:
            a = rng.uniform(0, 2 * np.pi)
            offset += rng.uniform(lo, hi) * np.array([np.cos(a), np.sin(a)])
        return offset

    def _stage_pose(self) -> tuple[float, float, float]:
        """Where the sample stage is: read per frame, so only its three axes."""
        axes = self.rig.axes
        return tuple(axes[name].position() if name in axes else 0.0 for name in ("stage.x", "stage.y", "rotary"))

    def designated_dot_um(self, manipulator: str) -> np.ndarray:
        """Where the designated marker dot is now, in the stage frame (the truth)."""
        m = self.rig.manipulators[manipulator]
        return MOUNTS[manipulator].to_stage(np.array(m.position_um()))

    def calibration_start(self, manipulator: str, z_um: float | None = None) -> tuple[float, float, float]:
        """What an operator does before calibrating: the manipulator position
        that puts its jaw in the middle of the view with the marker at stage
        height ``z_um`` (default: the tip ``CALIBRATION_TIP_HEIGHT_UM`` above the glass,
        so that the deepest calibration grid keeps it off the slide), and the optics
        focused there.  Returns that position (the manipulator's frame, µm)."""
        if z_um is None:
            z_um = CALIBRATION_TIP_HEIGHT_UM - MARKER_TO_TIP_UM[2]
        target = np.array([self.field_centre_um[0], self.field_centre_um[1], z_um])
        local = MOUNTS[manipulator].from_stage(target) - np.array([*JAW_MIDDLE_FROM_DOT_UM, 0.0])
        optics = self.rig.optics
        optics.move_focus(self.focus.steps_for_plane(z_um))
        self._optics_settle()
        return tuple(float(v) for v in local)

    def truth_in_manipulator_frame(self, manipulator: str, p_stage_um) -> np.ndarray:
        return MOUNTS[manipulator].from_stage(np.asarray(p_stage_um, dtype=np.float64))

    def tip_um(self, manipulator: str) -> np.ndarray:
        """Where the jaw's tip is now, in the stage frame (the truth)."""
        m = self.rig.manipulators[manipulator]
        return MOUNTS[manipulator].to_stage(np.array(m.position_um()) + np.asarray(MARKER_TO_TIP_UM))

    def _true_axis(self, name: str, scale: float = 1000.0) -> float:
        spec = self._axis_specs[name]
        unit = self.devices.units[spec.controller]
        return spec.direction * unit.read_channel(spec.channel) / scale

    def true_tip_um(self, manipulator: str) -> np.ndarray:
        """Where the jaw's tip is now (stage frame), read off the simulated
        controllers rather than through the driver: the handling model's view."""
        position = [self._true_axis(f"{manipulator}.{axis}") for axis in "xyz"]
        return MOUNTS[manipulator].to_stage(np.array(position) + np.asarray(MARKER_TO_TIP_UM))

    def true_stage_pose(self) -> tuple[float, float, float]:
        """(x µm, y µm, angle deg) of the sample stage, off the simulated controllers."""
        return tuple(self._true_axis(n, 1000.0 if n != "rotary" else 1e6) if n in self._axis_specs else 0.0
                     for n in ("stage.x", "stage.y", "rotary"))

    def load_scene(self, scene: FiberScene, *, seed: int = 0) -> None:
        """Put a new sample on the stage (same rig, same cameras and calibration)."""
        if tuple(scene.field_um) != tuple(self.scene.field_um):
            raise ParameterError(f"the new sample's field {scene.field_um} µm differs from the rig's "
                                 f"{self.scene.field_um} µm (the cameras look at its centre)")
        self.scene = scene
        self.handling.load(scene, seed=seed)

    def markers(self) -> list[JawMarker]:
        out = []
        for name, mount in MOUNTS.items():
            if name not in self.rig.manipulators:
                continue
            dot = self.designated_dot_um(name)
            heading = mount.heading_deg
            # the pattern's origin (missing corner) is one pitch before the designated dot along its first row
            a = np.radians(heading)
            origin = dot - self.pattern.pitch_um * np.array([np.cos(a), np.sin(a), 0.0])
            tip = self.tip_um(name)
            out.append(JawMarker(origin_um=tuple(origin), heading_deg=heading, pattern=self.pattern,
                                 tip_um=tuple(tip)))
        return out

    def close(self) -> None:
        self.devices.close()
