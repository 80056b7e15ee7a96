"""The station's 2D analysis of the views: pixel sizes on the glass, live frames and image files.

Pure reads of the station's state (calibrations, optics' zoom): safe on any
thread beside the station's own; the views are analysed in parallel on
``pool`` (the compiled kernels release the GIL).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.analysis.preview import preview_counts
from fibrobot_core.automation.targets import pixel_size_on_glass, pixel_steps_on_glass
from fibrobot_core.errors import BadInputError, FibrobotError
from fibrobot_core.vision.bit_depth import file_significant_bits, significant_bits
from fibrobot_core.vision.frames import read_image

STATS_STEP = 4  # the imaging setup's grey-level statistics on every 4th pixel


@dataclass
class ViewAnalysis:
    """One view's 2D analysis: the result (None when the frame was refused), the imaging setup's
    figures (when asked for) and the refusal's message."""

    result: object | None
    stats: dict | None
    error: str | None


def pixel_sizes_um(station, shapes) -> list[float]:
    """Each view's pixel footprint on the glass from its calibration, scaled by the zoom when the
    optics have been zoomed since (the calibration's own zoom gives it exactly)."""
    optics = station.rig.optics
    frames = station.frames
    if frames is None:  # not calibrated yet: the optics' magnification table, if any
        if optics is None:
            raise BadInputError("the pixel size is unknown (no calibration, no zoom optics in the rig "
                                "profile): calibrate the manipulators first (Rig > Calibrate)")
        return [optics.um_per_px()] * len(shapes)
    f = frames["N"]
    factor = 1.0 if optics is None else station.zoom / optics.zoom()
    return [pixel_size_on_glass(f.matrices[k], shapes[k][:2], f.glass_z_um) * factor for k in range(len(shapes))]


def analyze_views(station, images, pool, *, sizes=None, params: VisionParams | None = None,
                  counting: bool = False) -> list[ViewAnalysis]:
    """Each camera's 2D analysis (the 3D decision is Detect's); ``counting``: with the imaging setup's
    figures (counts, pixel sizes, saturated share, grey levels), also for a frame too saturated to analyse."""
    sizes = pixel_sizes_um(station, [im.shape for im in images]) if sizes is None else sizes
    f = None if station.frames is None else station.frames["N"]
    zoom_factor = 1.0 if f is None else sizes[0] / pixel_size_on_glass(f.matrices[0], images[0].shape, f.glass_z_um)
    params = params or station.vision_params or VisionParams()
    mode = station.mode
    flat_fields = station.imaging.flat_fields()
    own = station.significant_bits
    bits = [own[k] if k < len(own) else None for k in range(len(images))]

    def one(k: int) -> ViewAnalysis:
        image = images[k]
        stats = None
        flat_field = None if flat_fields is None or k >= len(flat_fields) else flat_fields[k]
        if counting:
            sample = image[::STATS_STEP, ::STATS_STEP]
            full = 2 ** significant_bits(sample, forced=params.segmentation.sixteen_bit_depth, known=bits[k])[0] - 1
            to_8bit = 255.0 / full
            steps = (sizes[k], sizes[k]) if f is None else \
                pixel_steps_on_glass(f.matrices[k], image.shape, f.glass_z_um)
            stats = {"counts": None, "error": None, "um_per_px": sizes[k],
                     "um_per_px_uv": tuple(v * zoom_factor for v in steps),
                     "saturated_percent": float(np.count_nonzero(sample >= full)) / sample.size * 100.0,
                     "background_grey": float(np.median(sample)) * to_8bit,
                     "bright_grey": float(np.percentile(sample, 99.9)) * to_8bit,
                     "previews": None if flat_field is None else flat_field_previews(image, flat_field, full)}
        try:
            result = analyze_image(image, um_per_px=sizes[k], params=params, mode=mode, flat_field=flat_field,
                                   significant_bits=bits[k])
        except FibrobotError as exc:  # e.g. a frame half saturated: the counts carry it
            if stats is not None:
                stats["error"] = str(exc)
            return ViewAnalysis(None, stats, str(exc))
        if stats is not None:
            stats["counts"] = preview_counts(image, result, params)
        return ViewAnalysis(result, stats, None)

    return list(pool.map(one, range(len(images))))


PREVIEW_STEP = 8  # the imaging setup's raw and corrected views beside each other: 1/8 of the frame a side


def flat_field_previews(image: np.ndarray, flat_field, full: float) -> tuple[np.ndarray, np.ndarray]:
    """(raw, corrected): the frame and its flat-field correction, reduced to 1/8 a side, as 8-bit grey
    levels stretched alike (four times: a dark-background frame shows its background's unevenness)."""
    size = (max(1, image.shape[1] // PREVIEW_STEP), max(1, image.shape[0] // PREVIEW_STEP))
    stretch = 4.0 * 255.0 / full
    raw = cv2.resize(image.astype(np.float32), size, interpolation=cv2.INTER_AREA)
    corrected = cv2.resize(flat_field.correct(image), size, interpolation=cv2.INTER_AREA)
    # the corrected background sits at 0: lifted to the raw frame's median, so the two compare
    corrected += float(np.median(raw))
    return tuple(np.clip(a * stretch, 0, 255).astype(np.uint8) for a in (raw, corrected))


def analyze_files(station, paths, pool, um_per_px: float | None = None) -> tuple[list, list]:
    """Image files (one per camera view) analysed as the live view would: (images, results).
    A frame of this camera's size gets its calibration's scale; another needs ``um_per_px``."""
    cameras = len(station.bench.cameras)
    if not paths or len(paths) > cameras:
        raise BadInputError(f"choose one image per camera view, 1 to {cameras}; got {len(paths)}")
    images = [read_image(p) for p in paths]
    sizes = []
    own = None
    for k, im in enumerate(images):
        if um_per_px is not None:
            sizes.append(float(um_per_px))
        elif im.shape[:2] == tuple(station.image_shape[:2]):
            own = own or pixel_sizes_um(station, [station.image_shape] * len(images))
            sizes.append(own[k])
        else:
            raise BadInputError(f"{paths[k]}: {im.shape[1]} x {im.shape[0]} px is not this camera's frame size: "
                                "give its µm per pixel")
    mode = station.mode
    bits = [file_significant_bits(p) for p in paths]  # what a TIFF's metadata says of its depth
    results = list(pool.map(lambda k: analyze_image(images[k], um_per_px=sizes[k], params=station.vision_params,
                                                    mode=mode, significant_bits=bits[k]), range(len(images))))
    return images, results
