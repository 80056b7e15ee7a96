"""A generated scene's ground truth as JSON: every fiber's 3D centerline,
width and brightness, the bonds and the debris, in the sample's own frame
(µm).  Loading it back gives the identical scene, so a run can be repeated
or checked later without the generator."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.files import json_text, read_json, write_text_atomically
from fibrobot_core.sim.scene import BondModel, DebrisModel, FiberModel, FiberScene

SCHEMA_VERSION = 1


def scene_to_dict(scene: FiberScene, **about) -> dict:
    """JSON-ready truth; ``about`` (e.g. ``seed``, ``kind``) is stored beside it."""
    return {
        "schema_version": SCHEMA_VERSION,
        "units": "µm; z up from the glass",
        **about,
        "field_um": list(scene.field_um),
        "fibers": [
            {"index": i, "width_um": f.width_um, "length_um": round(f.length_um, 3),
             "max_height_um": round(float(f.centerline_um[:, 2].max()), 3),
             "centerline_um": f.centerline_um.tolist(),
             "brightness": f.brightness.tolist()}
            for i, f in enumerate(scene.fibers)
        ],
        "bonds": [{"primary": b.primary, "secondary": b.secondary, "crossing_um": list(b.crossing_um),
                   "angle_deg": b.angle_deg} for b in scene.bonds],
        "debris": [{"centre_um": list(d.centre_um), "axes_um": list(d.axes_um), "heading_deg": d.heading_deg,
                    "brightness": d.brightness} for d in scene.debris],
    }


def scene_from_dict(data: dict, source: str = "scene truth") -> FiberScene:
    if not isinstance(data, dict) or data.get("schema_version") != SCHEMA_VERSION:
        raise BadInputError(f"{source}: not a Fibrobot scene truth file (schema_version {SCHEMA_VERSION} expected)")
    try:
        fibers = tuple(FiberModel(centerline_um=np.asarray(f["centerline_um"], dtype=np.float64),
                                  width_um=float(f["width_um"]),
                                  brightness=np.asarray(f["brightness"], dtype=np.float64)) for f in data["fibers"])
        bonds = tuple(BondModel(primary=int(b["primary"]), secondary=int(b["secondary"]),
                                crossing_um=tuple(map(float, b["crossing_um"])), angle_deg=float(b["angle_deg"]))
                      for b in data.get("bonds", []))
        debris = tuple(DebrisModel(centre_um=tuple(map(float, d["centre_um"])), axes_um=tuple(map(float, d["axes_um"])),
                                   heading_deg=float(d["heading_deg"]), brightness=float(d["brightness"]))
                       for d in data.get("debris", []))
        field = tuple(map(float, data["field_um"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise BadInputError(f"{source}: malformed scene truth ({type(exc).__name__}: {exc})") from exc
    for i, f in enumerate(fibers):
        if f.centerline_um.ndim != 2 or f.centerline_um.shape[1] != 3 or len(f.brightness) != len(f.centerline_um):
            raise BadInputError(f"{source}: fiber {i} needs an (N, 3) centerline and N brightness values")
    for b in bonds:
        if not (0 <= b.primary < len(fibers) and 0 <= b.secondary < len(fibers)):
            raise BadInputError(f"{source}: bond refers to fiber {max(b.primary, b.secondary)}, "
                                f"the scene has {len(fibers)}")
    return FiberScene(fibers=fibers, field_um=field, bonds=bonds, debris=debris)


def save_scene_truth(scene: FiberScene, path: str | Path, **about) -> Path:
    return write_text_atomically(path, json_text(scene_to_dict(scene, **about)))


def load_scene_truth(path: str | Path) -> FiberScene:
    path = Path(path)
    return scene_from_dict(read_json(path, "scene truth"), str(path))
