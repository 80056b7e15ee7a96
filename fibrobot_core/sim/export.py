"""Export what the simulated rig shows and what is really there: each
camera's frame (PNG) and one ground-truth JSON with the scene and each
camera's true 3x4 matrix, pixel size, zoom and stage pose at the moment of
capture.  Analyses and reconstructions can then be scored offline."""

from __future__ import annotations

from pathlib import Path

from fibrobot_core.errors import BadInputError
from fibrobot_core.files import json_text, write_text_atomically
from fibrobot_core.sim.scene_truth import scene_to_dict
from fibrobot_core.vision.frames import write_png


def export_views(sim, out_dir: str | Path, *, about: dict | None = None) -> dict:
    """Grab every camera of ``sim`` (a :class:`~fibrobot_core.sim.rig.SimulatedRig`)
    into ``out_dir``; returns the truth document written as ``truth.json``."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInputError(f"cannot create {out}: {exc.strerror or exc}") from exc
    x_um, y_um, angle_deg = sim._stage_pose()
    views = []
    for k, cam in enumerate(sim.cameras):
        frame = cam.grab()
        name = f"view{k + 1}.png"
        try:
            write_png(out / name, frame.image)
        except OSError as exc:
            raise BadInputError(f"cannot write {out / name}: {exc.strerror or exc}") from exc
        geometry = cam.geometry
        views.append({"camera": cam.name, "image": name, "timestamp_s": frame.timestamp_s,
                      "P_stage": None if geometry is None else geometry.P.tolist(),
                      "radial_distortion_px": 0.0 if geometry is None else geometry.distortion_px})
    document = scene_to_dict(sim.scene, **(about or {}))
    document["capture"] = {
        "rig": sim.profile.name, "layout": sim.profile.layout, "zoom": sim.rig.optics.zoom(),
        "um_per_px": sim.um_per_px, "focus_steps": sim.rig.optics.focus_steps(),
        "stage_um_deg": {"x_um": x_um, "y_um": y_um, "rotary_deg": angle_deg,
                         "rotary_axis_um": list(sim.field_centre_um[:2])},
        "note": "P_stage maps the stage frame (the scene moved by the stage pose) to pixels",
        "views": views,
    }
    try:
        write_text_atomically(out / "truth.json", json_text(document))
    except OSError as exc:
        raise BadInputError(f"cannot write {out / 'truth.json'}: {exc.strerror or exc}") from exc
    return document
