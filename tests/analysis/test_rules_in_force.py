"""The stereo analysis decides with the parameter tree it is given: a changed bond rule, dry-fiber
rule or reconstruction limit changes the decision (issue 20: every rule tunable, none a constant)."""

from __future__ import annotations

import dataclasses

import pytest

from fibrobot_core.analysis.pair import analyze_pair
from fibrobot_core.analysis.params import VisionParams
from fibrobot_core.grasp.bond import BondGraspParams
from fibrobot_core.grasp.params import DryGraspParams
from fibrobot_core.sim.sample_mix import make_scene
from fibrobot_core.station.bench import open_bench
from fibrobot_core.stereo.params import StereoParams


@pytest.fixture(scope="module")
def bond_views():
    bench = open_bench(zoom=2, seed=0, scene=make_scene("bond", 0))  # its bond 2 is graspable as generated
    try:
        sim = bench.simulation
        yield [c.grab().image for c in sim.cameras], [c.geometry.P for c in sim.cameras]
    finally:
        bench.close()


@pytest.fixture(scope="module")
def fiber_views():
    bench = open_bench(zoom=2, seed=0, scene=make_scene("dry-fiber", 0))
    try:
        sim = bench.simulation
        yield [c.grab().image for c in sim.cameras], [c.geometry.P for c in sim.cameras]
    finally:
        bench.close()


def _objects(views, mode, params=None, kind=None):
    images, Ps = views
    return [o for o in analyze_pair(images, Ps, mode=mode, params=params)["objects"]
            if kind is None or o["class"] == kind]


def _graspable(objects):
    return [o for o in objects if o["reason"] is None and o.get("grasp", {}).get("graspable")]


def test_a_changed_bond_rule_changes_the_decision(bond_views):
    before = _graspable(_objects(bond_views, "bond", kind="bond"))
    assert before, "the generated bond scene has a graspable bond"
    rules = {r["name"]: r for r in before[0]["grasp"]["rules"]}
    assert rules["bond_distance"]["threshold"] == BondGraspParams().d_p_um
    # the primary points at least 2 mm from the bond: no fiber of the scene is that long either side
    strict = VisionParams(grasp_bond=BondGraspParams(d_p_um=2000.0))
    after = _objects(bond_views, "bond", strict, kind="bond")
    assert not _graspable(after)
    again = min(after, key=lambda o: sum((a - b) ** 2 for a, b in zip(o["bond_point_um"], before[0]["bond_point_um"])))
    assert again["grasp"]["failed_rule"] == "primary_points" and again["reason"].startswith("not graspable")
    # and a looser secondary distance moves W nearer the bond, its threshold recorded
    loose = VisionParams(grasp_bond=BondGraspParams(d_s_um=200.0))
    near = _graspable(_objects(bond_views, "bond", loose, kind="bond"))
    assert near
    s = {r["name"]: r for r in near[0]["grasp"]["rules"]}["secondary_distance"]
    assert s["threshold"] == 200.0 and s["value"] <= rules["secondary_distance"]["value"]


def test_the_bond_certainty_limit_is_the_trees(bond_views):
    tight = VisionParams(grasp_bond=BondGraspParams(max_uncertainty_um=0.1))
    after = _objects(bond_views, "bond", tight, kind="bond")
    assert not _graspable(after)
    assert any(o.get("grasp", {}).get("failed_rule") == "certainty" for o in after)
    certainty = [r for o in after for r in o.get("grasp", {}).get("rules", []) if r["name"] == "certainty"]
    assert certainty and all(r["threshold"] == 0.1 for r in certainty)


def test_a_changed_dry_rule_changes_the_decision(fiber_views):
    before = _graspable(_objects(fiber_views, "dry-fiber", kind="fiber"))
    assert before
    rules = {r["name"]: r for r in before[0]["grasp"]["rules"]}
    assert any(r.get("threshold") == DryGraspParams().l_min_um for r in rules.values())
    strict = VisionParams(grasp_dry=DryGraspParams(l_min_um=20000.0, e_max_um=20000.0))
    assert not _graspable(_objects(fiber_views, "dry-fiber", strict, kind="fiber"))


def test_the_reconstructions_trust_limits_are_the_trees(fiber_views):
    fussy = VisionParams(stereo=StereoParams(max_residual_px=0.05, max_uncertainty_um=0.1, max_uncertain_share=0.0))
    after = _objects(fiber_views, "dry-fiber", fussy, kind="fiber")
    assert after and not _graspable(after)
    assert all(o["reason"] is not None for o in after)


def test_the_curvature_methods_k_and_w_reach_the_reconstruction(fiber_views):
    a = _objects(fiber_views, "dry-fiber", VisionParams(stereo=StereoParams(method="curvature")), kind="fiber")
    b = _objects(fiber_views, "dry-fiber", VisionParams(stereo=StereoParams(method="curvature", k_um=120.0,
                                                                            w_um=60.0)), kind="fiber")
    curves = [(x["centerline_um"], y["centerline_um"]) for x, y in zip(a, b) if "centerline_um" in x
              and "centerline_um" in y]
    assert curves and any(x != y for x, y in curves)
    assert all(o.get("method") in (None, "curvature") for o in a + b)


def test_the_tree_is_a_dataclass_whole():  # (a RunParams is a VisionParams: the analysis reads either)
    from fibrobot_core.automation.run_params import RunParams

    assert isinstance(RunParams(), VisionParams)
    names = [f.name for f in dataclasses.fields(RunParams)]
    assert names[:len(dataclasses.fields(VisionParams))] == [f.name for f in dataclasses.fields(VisionParams)]
    assert {"motion", "touch_down", "autofocus"} <= set(names)


def test_a_bonds_reconstruction_takes_the_trees_trust_limits(bond_views):
    fussy = VisionParams(stereo=StereoParams(max_residual_px=0.05))
    after = _objects(bond_views, "bond", fussy, kind="bond")
    assert after and not _graspable(after)
    assert all(o["reason"] is not None for o in after)
