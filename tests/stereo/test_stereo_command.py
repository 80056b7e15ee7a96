"""fibrobot analyze on stereo pairs: simulated views in, 3D centerlines and grasp points out."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fibrobot_core.cli import main
from fibrobot_core.sim.scene_truth import scene_from_dict
from fibrobot_core.stereo.compare import compare_curves


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    out = tmp_path_factory.mktemp("pair")
    assert main(["sim-scene", "--out", str(out), "--seed", "3", "--zoom", "2"]) == 0
    truth = json.loads((out / "truth.json").read_text(encoding="utf-8"))
    views = truth["capture"]["views"]
    matrices = out / "matrices.json"
    matrices.write_text(json.dumps({"P1": views[0]["P_stage"], "P2": views[1]["P_stage"]}), encoding="utf-8")
    return out, truth, matrices


def test_dry_fibers_come_out_in_3d_where_they_are(pair, capsys):
    out, truth, matrices = pair
    scene = scene_from_dict(truth)
    assert main(["analyze", "--mode", "dry-fiber", "--camera-matrices", str(matrices),
                 str(out / "view1.png"), str(out / "view2.png"), "--json", str(out / "r.json")]) == 0
    doc = json.loads((out / "r.json").read_text(encoding="utf-8"))
    assert doc["schema_version"] == 1 and doc["frame"] == "camera-matrices"
    objects = doc["pairs"][0]["objects"]
    good = [o for o in objects if o["reason"] is None and "centerline_um" in o]
    assert len(good) >= 2
    for o in good:
        c = np.asarray(o["centerline_um"])
        best = min(compare_curves(c, f.centerline_um).mean_um for f in scene.fibers)
        assert best < 10.0
        assert len(o["uncertainty_um"]) == len(c) and o["method"] == "epipolar"
        if "grasp_points_um" in o:
            assert set(o["grasp_points_um"]) == {"N", "S"} and -90 < o["alignment_deg"] <= 90
    assert all(o["reason"] for o in objects if o not in good)  # everything else says why


def test_bonds_come_out_as_two_fibers(pair):
    out, truth, matrices = pair
    assert main(["analyze", "--mode", "bond", "--camera-matrices", str(matrices),
                 str(out / "view1.png"), str(out / "view2.png"), "--json", str(out / "b.json")]) == 0
    objects = json.loads((out / "b.json").read_text(encoding="utf-8"))["pairs"][0]["objects"]
    bonds = [o for o in objects if o["class"] == "bond" and "fibers" in o]
    assert len(bonds) == len(truth["bonds"])
    for b in bonds:
        crossing = min((np.asarray(t["crossing_um"]) for t in truth["bonds"]),
                       key=lambda c: np.linalg.norm(c[:2] - np.asarray(b["bond_point_um"])[:2]))
        off = np.linalg.norm(crossing[:2] - np.asarray(b["bond_point_um"])[:2])
        if "grasp" in b and b["grasp"]["graspable"]:
            assert set(b["grasp_points_um"]) == {"N", "S", "W"} and b["reason"] is None
        if b["reason"] is None:
            assert off < 20.0
        else:  # a fiber of the bond lies along the epipolar lines: said, and still roughly right
            assert "rotate the stage" in b["reason"] and off < 50.0


def test_bad_stereo_input_is_named(pair, tmp_path, capsys):
    out, _truth, matrices = pair
    assert main(["analyze", "--mode", "dry-fiber", "--camera-matrices", str(matrices), str(out / "view1.png")]) == 2
    assert "in pairs" in capsys.readouterr().err
    bad = tmp_path / "m.json"
    bad.write_text('{"P1": [[1, 2]]}', encoding="utf-8")
    assert main(["analyze", "--mode", "dry-fiber", "--camera-matrices", str(bad),
                 str(out / "view1.png"), str(out / "view2.png")]) == 2
    assert "expected" in capsys.readouterr().err
    assert main(["analyze", "--camera-matrices", str(matrices), str(out / "view1.png"), str(out / "view2.png")]) == 2
    assert "stereo modes" in capsys.readouterr().err


def test_public_synthetic_curves_through_the_command(shared_data, tmp_path):
    """Fabbri & Kimia's curves, each drawn as a bright line in its own pair of
    views (one scene unit taken as 10 µm), through `fibrobot analyze`."""
    import cv2

    from tests.stereo.synthcurves import load_synthcurves

    scale = 10.0
    curves, Ps, proj = load_synthcurves(shared_data, (0, 1))
    S = np.diag([1 / scale, 1 / scale, 1 / scale, 1.0])
    matrices = tmp_path / "m.json"
    matrices.write_text(json.dumps({"P1": (Ps[0] @ S).tolist(), "P2": (Ps[1] @ S).tolist()}), encoding="utf-8")
    rng = np.random.default_rng(0)
    chosen = [i for i, c in enumerate(curves) if len(c) >= 80][:6]
    names = []
    for i in chosen:
        for v in range(2):
            img = np.full((560, 500), 8, np.uint8)
            pts = np.round(proj[v][i] * 16).astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(img, [pts], False, 180, 5, cv2.LINE_AA, 4)
            noise = rng.normal(0, 2, img.shape).clip(0, 255).astype(np.uint8)
            cv2.imwrite(str(tmp_path / f"c{i}_v{v}.png"), cv2.add(cv2.GaussianBlur(img, (0, 0), 0.8), noise))
            names.append(str(tmp_path / f"c{i}_v{v}.png"))
    assert main(["analyze", "--mode", "dry-fiber", "--camera-matrices", str(matrices), *names,
                 "--json", str(tmp_path / "r.json")]) == 0
    pairs = json.loads((tmp_path / "r.json").read_text(encoding="utf-8"))["pairs"]
    reconstructed = 0
    for pair, i in zip(pairs, chosen):
        for o in pair["objects"]:
            assert o["reason"] or "centerline_um" in o  # a curve, or why not
            if "centerline_um" in o:
                reconstructed += 1
                c = compare_curves(np.asarray(o["centerline_um"]), curves[i] * scale)
                assert c.mean_um < 5.0 and c.coverage > 0.9  # half a scene unit
    assert reconstructed >= 4


def test_a_calibration_from_another_zoom_is_refused(pair, tmp_path, capsys):
    out, truth, _matrices = pair
    views = truth["capture"]["views"]
    cal = {"format": "fibrobot.calibration", "version": 1, "created": "2026-12-13T10:00:00+00:00",
           "manipulator": "N", "rig": {"name": "Fibrobot II (simulated)"}, "zoom": 2.0,
           "cameras": [{"name": f"camera {k + 1}", "P": v["P_stage"]} for k, v in enumerate(views)]}
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(cal), encoding="utf-8")
    images = [str(out / "view1.png"), str(out / "view2.png")]
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(path), "--zoom", "3", *images]) == 2
    assert "was made at 2X; the optics are at 3X" in capsys.readouterr().err
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(path), "--zoom", "2", *images,
                 "--json", str(tmp_path / "r.json")]) == 0
    doc = json.loads((tmp_path / "r.json").read_text(encoding="utf-8"))
    assert doc["frame"] == "N" and doc["pairs"][0]["objects"]


def _views_and_matrices(pair):
    from fibrobot_core.vision.frames import read_image

    out, _truth, matrices = pair
    m = json.loads(matrices.read_text(encoding="utf-8"))
    return [read_image(out / "view1.png"), read_image(out / "view2.png")], [np.asarray(m["P1"]), np.asarray(m["P2"])]


def test_a_fiber_missing_from_one_view_or_cut_by_the_border_gets_its_reason(pair):
    from fibrobot_core.analysis.pair import analyze_pair

    images, Ps = _views_and_matrices(pair)
    full = analyze_pair(images, Ps, mode="dry-fiber")["objects"]
    target = next(o for o in full if o["class"] == "fiber" and o["reason"] is None)
    # view 2 without that fiber (painted over with the background): the counts differ, the rest still pairs
    blanked = images[1].copy()
    p2 = np.asarray(target["correspondences"])[:, 1]
    lo, hi = np.floor(p2.min(axis=0)).astype(int) - 30, np.ceil(p2.max(axis=0)).astype(int) + 30
    blanked[max(lo[1], 0):hi[1], max(lo[0], 0):hi[0]] = int(np.median(images[1]))
    res = analyze_pair([images[0], blanked], Ps, mode="dry-fiber")
    assert res["view_objects"][0] != res["view_objects"][1]
    again = next(o for o in res["objects"] if o["id"] == target["id"])
    assert "centerline_um" not in again and "one view only" in again["reason"]
    assert any(o["reason"] is None and "centerline_um" in o for o in res["objects"])
    # both views cut through the middle of the fiber: its ends are unknown, no 3D curve is given
    cut_u = int(np.median(np.asarray(target["path_px"])[:, 0]))
    cut = analyze_pair([im[:, :cut_u] for im in images], Ps, mode="dry-fiber")["objects"]
    near = [o for o in cut if o["class"] == "fiber" and o["touches_border"]]
    assert near and all("centerline_um" not in o and "border" in o["reason"] for o in near)


def test_the_zoom_is_never_guessed_between_a_stores_zooms_and_frames_carry_theirs(pair, tmp_path, capsys):
    """A store holding 2X and 3X calibrations: without --zoom the images' own zoom (run-folder
    frames record it) chooses; plain images are refused, naming the zooms; a frame taken at
    another zoom than the calibrations' is refused."""
    import tifffile

    from fibrobot_core.calibration.store import CalibrationStore
    from fibrobot_core.vision.frames import read_image

    out, truth, _matrices = pair
    views = truth["capture"]["views"]
    store = CalibrationStore(tmp_path / "store")
    for zoom, hour in ((2.0, 10), (3.0, 11)):  # (the 3X matrices stand in for ones measured there)
        store.save({"format": "fibrobot.calibration", "version": 1, "created": f"2026-12-13T{hour}:00:00+00:00",
                    "manipulator": "N", "rig": {"name": "Fibrobot II (simulated)"}, "zoom": zoom,
                    "cameras": [{"name": f"camera {k + 1}", "P": v["P_stage"]} for k, v in enumerate(views)]})
    pngs = [str(out / "view1.png"), str(out / "view2.png")]
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(store.folder), *pngs]) == 2
    assert "are for zooms 2X, 3X: say which with --zoom" in capsys.readouterr().err

    def frames_at(zoom: float) -> list[str]:
        paths = []
        for k, png in enumerate(pngs):
            path = tmp_path / f"z{zoom:g}_camera-{k + 1}.tiff"
            tifffile.imwrite(path, read_image(png), description=json.dumps({"zoom": zoom}), metadata=None)
            paths.append(str(path))
        return paths

    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(store.folder), *frames_at(2.0),
                 "--json", str(tmp_path / "r.json")]) == 0  # the frames' 2X chose the 2X calibration
    doc = json.loads((tmp_path / "r.json").read_text(encoding="utf-8"))
    assert doc["pairs"][0]["objects"] and doc["pairs"][0]["error"] is None
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(store.folder), "--zoom", "3",
                 *frames_at(2.0)]) == 2
    assert "was taken at 2X but the calibrations are for 3X" in capsys.readouterr().err
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(store.folder),
                 frames_at(2.0)[0], frames_at(3.0)[1]]) == 2
    assert "taken at different zooms" in capsys.readouterr().err
