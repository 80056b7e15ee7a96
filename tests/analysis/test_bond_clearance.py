"""A bond's grasp points keep the jaws' clearance from debris, on rendered views of a generated bond scene."""

from __future__ import annotations

import dataclasses

import numpy as np

from fibrobot_core.analysis.pair import analyze_pair
from fibrobot_core.grasp.bond import BondGraspParams
from fibrobot_core.sim.sample_mix import make_scene
from fibrobot_core.sim.scene import DebrisModel
from fibrobot_core.station.bench import open_bench


def _bonds(sim):
    Ps = [c.geometry.P for c in sim.cameras]
    res = analyze_pair([c.grab().image for c in sim.cameras], Ps, mode="bond")
    return [o for o in res["objects"] if o["class"] == "bond"]


def test_a_particle_beside_a_bonds_grasp_point_is_kept_out_of_the_jaws():
    scene = make_scene("bond", 0)  # its bond 2 is graspable as generated (the stage at 0: its frame is the scene's)
    bench = open_bench(zoom=2, seed=0, scene=scene)
    try:
        sim = bench.simulation
        before = next(o for o in _bonds(sim) if o["reason"] is None)
        w = np.asarray(before["grasp_points_um"]["W"])
        # a particle on the glass 100-130 µm beside W (within the jaws' clearance), far enough off every
        # fiber that the tilted views see it apart from them (W's fiber is lifted ~100 µm off the glass)
        fibers = np.vstack([f.centerline_um[:, :2] for f in scene.fibers])
        spot = None
        for radius in (100.0, 115.0, 130.0):
            for angle in np.radians(np.arange(0, 360, 15)):
                cand = w[:2] + radius * np.array([np.cos(angle), np.sin(angle)])
                if np.min(np.linalg.norm(fibers - cand, axis=1)) > 80.0:
                    spot = cand
                    break
            if spot is not None:
                break
        assert spot is not None
        particle = DebrisModel(centre_um=(float(spot[0]), float(spot[1]), 12.0), axes_um=(30.0, 24.0),
                               heading_deg=0.0, brightness=160.0)
        sim.load_scene(dataclasses.replace(scene, debris=scene.debris + (particle,)), seed=0)
        after = min(_bonds(sim), key=lambda o: np.linalg.norm(np.subtract(o["bond_point_um"], before["bond_point_um"])))
        rules = {r["name"]: r for r in after["grasp"]["rules"]}
        clearance = BondGraspParams().jaw_clearance_um
        if after["reason"] is None:  # W moved away from the particle, every point clear of it
            for p in after["grasp_points_um"].values():
                assert np.linalg.norm(np.asarray(p)[:2] - spot) >= clearance - 15.0  # the particle's own size
            assert np.linalg.norm(np.asarray(after["grasp_points_um"]["W"]) - w) > 30.0
            assert rules["clearance"]["value"] >= clearance and rules["clearance"]["threshold"] == clearance
        else:
            assert after["grasp"]["failed_rule"] == "clearance"
    finally:
        bench.close()
