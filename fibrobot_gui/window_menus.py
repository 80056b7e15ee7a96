"""The main window's menus: File (run folders, offline images, export, screenshot), View (live
view, the overlay layers) and Rig (the wizards)."""

from __future__ import annotations

OVERLAY_LAYERS = ("outlines", "skeletons", "end and branch points", "rules", "grasp points", "gripper tips",
                  "scale bar", "epipolar line")


def build(window) -> None:
    m = window.menuBar().addMenu("&File")
    m.addAction("New run folder", window.session.new_run)
    m.addAction("Open run folder…", window.open_run)
    m.addAction("Open images for offline analysis…", window.open_images)
    m.addAction("Annotate grasp points on the offline images…", window.annotate)
    m.addSeparator()
    m.addAction("Export results as CSV…", window.export_csv)
    m.addAction("Save screenshot…", window.save_screenshot)
    m.addSeparator()
    m.addAction("Quit", window.close)
    v = window.menuBar().addMenu("&View")
    window.live_action = v.addAction("Live view")
    window.live_action.setCheckable(True)
    window.live_action.setChecked(True)
    window.live_action.toggled.connect(window._live_view)
    v.addSeparator()
    window.overlay_actions = {}
    for name in OVERLAY_LAYERS:
        a = v.addAction(f"Show {name}")
        a.setCheckable(True)
        a.setChecked(True)
        a.toggled.connect(lambda on, name=name: [view.set_layer(name, on) for view in window.views])
        window.overlay_actions[name] = a
    v.addSeparator()
    v.addAction("Default layout", window.default_layout)
    r = window.menuBar().addMenu("&Rig")
    r.addAction("Reference all axes…", window.reference)
    window.reference_menu = r.addMenu("Reference one controller")  # filled when the rig opens
    r.addSeparator()
    r.addAction("Calibrate a manipulator…", window.calibrate)
    r.addAction("Imaging setup for this zoom…", window.imaging_setup)
    r.addAction("Autofocus at this zoom", window.autofocus)
    r.addAction("Touch down (measure the glass)…", window.touch_down)
