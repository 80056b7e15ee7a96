"""Heights measured on the simulated rig: the autofocus's error against the simulator's in-focus position,
as a fraction of the depth of field, per zoom (the realistic Mono12 cameras), and the touch-down's glass
height error per manipulator against the simulator's glass (its own mount geometry).

    python benchmarks/bench_heights.py [--zooms 1.2 2 3.3 5 7] [--cameras 1]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from fibrobot_core.automation.autofocus import Autofocus
from fibrobot_core.automation.frames import RigFrames
from fibrobot_core.calibration.run import CalibrationSettings
from fibrobot_core.sim.rig import SAMPLE_HEIGHT_UM, SimulatedRig


def bench_autofocus(zooms, n_cameras: int) -> None:
    sim = SimulatedRig(zoom=2.0)
    optics = sim.rig.optics
    print("zoom  DOF µm  found  truth  error µm  error/DOF  frames  wall s")
    try:
        for zoom in zooms:
            optics.set_zoom(zoom)
            optics.move_focus(8000)
            optics.wait_idle(sim.clock)
            t = time.perf_counter()
            sweep = Autofocus(optics, sim.cameras[:n_cameras], sim.clock).run()
            truth = sim.focus.steps_for_plane(SAMPLE_HEIGHT_UM)
            dof = sim.focus.depth_of_field_um(zoom)
            err = (sweep.in_focus_steps - truth) * sim.focus.um_per_step
            print(f"{zoom:4.2f}  {dof:6.1f}  {sweep.in_focus_steps:5d}  {truth:5d}  {err:8.2f}  {abs(err) / dof:9.4f}  "
                  f"{sweep.frames:6d}  {time.perf_counter() - t:6.1f}")
    finally:
        sim.close()


def bench_touch_down() -> None:
    os.environ.setdefault("FIBROBOT_DATA_DIR", tempfile.mkdtemp(prefix="bench-heights-"))
    from fibrobot_core.station.station import Station

    station = Station("bond", calibration_settings=CalibrationSettings(grid=(3, 3, 3), validation=(3, 3, 2)))
    try:
        frames = RigFrames.from_calibrations(station.calibrations, station.profile)  # without a touch-down
        guessed = {n: f.glass_z_um - f.marker_to_tip_um[2] for n, f in frames.frames.items()}
        found = station.touch_down()
        glass = station.bench.simulation.glass
        print("manipulator  truth z µm  touch-down z µm  error µm  debris guess z µm  guess error µm")
        for name, td in found.items():
            truth = glass.contact_z_um(name)
            print(f"{name:11s}  {truth:10.2f}  {td.contact_z_um:15.2f}  {td.contact_z_um - truth:8.2f}  "
                  f"{guessed[name]:17.2f}  {guessed[name] - truth:14.2f}")
    finally:
        station.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--zooms", type=float, nargs="+", default=[1.2, 2.0, 3.3, 5.0, 7.0])
    ap.add_argument("--cameras", type=int, default=1, choices=(1, 2))
    args = ap.parse_args()
    bench_autofocus(args.zooms, args.cameras)
    bench_touch_down()


if __name__ == "__main__":
    main()
