"""The bench a procedure runs on: the rig (axes, grippers, stages, lights,
optics), its cameras, and the clock everything shares.

``open_bench`` builds it from a rig profile.  A profile whose devices are
all the built-in simulator's gives the simulated rig, on a virtual clock by
default (simulated motion at real stage speeds costs no wall time, while
simulated time is still accounted) or on the real clock with
``realtime=True``.  Any other profile gives the real devices, on the real
clock; a profile that mixes simulated and real devices is refused.
"""

from __future__ import annotations

import glob
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from fibrobot_core.calibration.identity import CameraIdentity, RigIdentity
from fibrobot_core.clock import RealClock, VirtualClock, is_virtual
from fibrobot_core.errors import DeviceError, ParameterError
from fibrobot_core.hardware.cameras import Camera, Frame, ReplayCamera
from fibrobot_core.hardware.frame_sync import DEFAULT_SYNC, SyncParams, settled_views
from fibrobot_core.hardware.genicam import GenICamCamera
from fibrobot_core.hardware.profile import CameraSpec, RigProfile, load_profile
from fibrobot_core.hardware.rig import Rig
from fibrobot_core.sim.rig import SimulatedRig


@dataclass
class Bench:
    rig: Rig
    cameras: list[Camera]
    clock: object
    simulated: bool
    simulation: object | None = field(default=None, repr=False)  # the SimulatedRig, for its ground truth
    # one taker of the cameras' frames at a time: a stereo pair is taken whole (both triggered, both
    # fetched) before the live view takes its next frames, which would else take a triggered frame or
    # push a free-running camera's frame counter past the pair's instant
    acquisition: threading.RLock = field(default_factory=threading.RLock, repr=False, compare=False)

    @property
    def profile(self) -> RigProfile:
        return self.rig.profile

    @property
    def virtual_time(self) -> bool:
        """Simulated time that passes only in sleeps (not once paced): computing costs it nothing."""
        return is_virtual(self.clock)

    def views(self, params: SyncParams = DEFAULT_SYNC) -> list[Frame]:
        """One frame of each camera, exposed after the rig's last move settled, the views within
        ``params.pair_tolerance_ms`` of each other (a pair out of sync retaken, then refused)."""
        with self.acquisition:
            return settled_views(self.cameras, self.rig.motion.settled_s, params=params)

    def live_frames(self) -> tuple[list[Frame], float] | None:
        """The next frame of each camera, whenever exposed (the live view), and the monotonic time the
        first was delivered (a camera paces its grabs); a procedure's pair is never split by them.  None
        while a procedure is taking frames (a pair, a flat-field capture): the live view never waits for
        it, it shows its last frames meanwhile."""
        if not self.acquisition.acquire(blocking=False):
            return None
        frames, first = [], None
        try:
            for cam in self.cameras:
                frames.append(cam.grab())
                first = first or time.monotonic()
        finally:
            self.acquisition.release()
        return frames, first

    def frame_counts(self) -> dict[str, dict[str, int]]:
        """Each camera's frames so far: grabbed, stale (exposed before a settle, discarded), dropped."""
        return {c.name: {"grabbed": c.grabbed, "stale": c.stale, "dropped": c.dropped} for c in self.cameras}

    def identity(self) -> RigIdentity:
        """What a calibration must have been made on to be used here: the profile, its cameras as they
        report themselves (in the profile's order), the manipulators."""
        profile = self.profile
        return RigIdentity(profile_name=profile.name, layout=profile.layout, simulated=self.simulated,
                           manipulators=tuple(self.rig.manipulators),
                           cameras=tuple(CameraIdentity(c.name, c.model, c.serial) for c in self.cameras))

    def close(self) -> None:
        for cam in self.cameras:
            try:
                cam.close()
            except DeviceError:
                pass
        if self.simulation is not None:
            self.simulation.close()
        else:
            self.rig.close()


def open_camera(spec: CameraSpec) -> Camera:
    """A real camera of the profile: GenICam by serial number, or a replay."""
    if spec.source == "replay":
        return ReplayCamera(spec.name, spec.path, serial=spec.serial)
    if spec.source == "genicam":
        cti = spec.cti or _default_cti()
        return GenICamCamera(spec.name, serial_number=spec.serial, cti_path=cti, pixel_format=spec.pixel_format)
    raise ParameterError(f"camera {spec.name!r} is simulated (source = \"sim\"): use the simulated rig (--sim)")


def _default_cti() -> str | None:
    for folder in os.environ.get("GENICAM_GENTL64_PATH", "").split(os.pathsep):
        found = sorted(glob.glob(os.path.join(folder, "*.cti"))) if folder else []
        if found:
            return found[0]
    return None


def open_bench(profile: RigProfile | str | Path | None = None, *, realtime: bool = False, zoom: float = 3.0,
               seed: int = 0, scene=None, reference: bool = True, force_calibrations=None) -> Bench:
    """Connect the bench of ``profile`` (default: the simulated Fibrobot II).

    ``zoom`` and ``seed`` (and ``scene``) set up the simulated rig; real
    optics stay where they are.  The simulated rig powers up unreferenced;
    ``reference``: it is referenced at once (through the driver, as
    ``Rig.reference``); a real rig is never referenced here.  ``force_calibrations``: the folder of
    the force sensors' calibrations, the newest of each applied (None: the sensors as they read).
    """
    profile = profile if isinstance(profile, RigProfile) else load_profile(profile)
    if profile.simulated:
        clock = RealClock() if realtime else VirtualClock()
        sim = SimulatedRig(profile=profile, clock=clock, zoom=zoom, seed=seed, scene=scene, reference=reference,
                           force_calibrations=force_calibrations)
        return Bench(rig=sim.rig, cameras=list(sim.cameras), clock=clock, simulated=True, simulation=sim)
    if profile.partly_simulated:
        raise ParameterError(f"rig profile {profile.source} mixes simulated (\"sim\") and real devices: "
                             "make every controller, camera and the optics real, or every one \"sim\"")
    clock = RealClock()
    rig = Rig.open(profile, clock=clock, force_calibrations=force_calibrations)
    cameras: list[Camera] = []
    try:
        for spec in profile.cameras:
            cameras.append(open_camera(spec))
    except BaseException:
        for cam in cameras:
            cam.close()
        rig.close()
        raise
    return Bench(rig=rig, cameras=cameras, clock=clock, simulated=False)
