"""The overlays' colours, one meaning each (the legend under the camera views lists them).

A skeleton's colour says what the analysis decided about the object: green only for a fiber the
rules found graspable.  The live 2D analysis of a stereo rig cannot decide that (the decision is
3D: Detect and the cycles make it), so there a fiber it finds is drawn in the "found" colour, not
green.  The grippers' colours are kept apart from the classes' (N is not the red of "set aside").
"""

from __future__ import annotations

#: skeleton classes: meaning -> (RGB, the legend's words)
CLASSES: dict[str, tuple[tuple[int, int, int], str]] = {
    "graspable": ((60, 230, 110), "graspable fiber"),
    "fiber": ((175, 185, 205), "fiber found (not judged in 2D: Detect decides)"),
    "borderline": ((255, 120, 0), "borderline (a rule within its noise: not grasped unless allowed)"),
    "set aside": ((235, 55, 55), "set aside (the rule beside it)"),
    "bond": ((70, 210, 240), "bond"),
}
#: the grippers' grasp points, tips and jaws (views and 3D view)
GRIPPERS: dict[str, tuple[int, int, int]] = {"N": (240, 90, 220), "S": (80, 130, 255), "W": (255, 205, 40)}
OUTLINE = (250, 220, 90, 170)  # the segmentation's outlines (thin, translucent)
END_POINTS = (255, 255, 0)  # small open circles
BRANCH_POINTS = (255, 255, 255)  # small open squares
RULE_NOTE = (240, 120, 120)  # the text of why an object was set aside (the set-aside colour, lighter)
EPIPOLAR = (200, 200, 200)  # dashed
SCALE_BAR = (255, 255, 255)
ANNOTATION = (255, 150, 40)  # the operator's own grasp points (annotation): crosses, open rings while marking


def rgb(meaning: str) -> tuple[int, int, int]:
    """The colour of a skeleton class (see :data:`CLASSES`)."""
    return CLASSES[meaning][0]


def gripper_rgb(gripper: str) -> tuple[int, int, int]:
    return GRIPPERS.get(gripper, (255, 255, 255))
