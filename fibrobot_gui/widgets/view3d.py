"""The 3D view (VTK): fiber centerlines as tubes of their width, grasp points,
the grippers' jaws at their live positions, the sample holder (the glass),
a planned calibration trajectory, axes with a µm scale; presets top /
camera 1 / camera 2.

Everything is in N's frame (µm), the frame the detection and the camera
views use.  The rig's frames are left-handed as the cameras see them
(x along the image's u, y along v, z up towards the cameras), VTK's world
is right-handed: points go through a *display map* (a signed permutation,
``data_to_display``) chosen from the calibration so that the top preset
shows u to the right and v down like the camera images, without mirroring
the scene's depth (what is higher stays nearer the viewer).

Live updates (the jaws) only move actors and re-render at most at
``RENDER_INTERVAL_S`` (software OpenGL costs ~35 ms a render).

Without a working OpenGL (or without VTK) it shows a message instead and
the rest of the application works."""

from __future__ import annotations

import time

import numpy as np
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QHBoxLayout, QLabel, QPushButton, QVBoxLayout, QWidget

from fibrobot_core.stereo.curves import resample
from fibrobot_gui.palette import GRIPPERS
from fibrobot_gui.widgets.scene3d_geometry import JawPose, display_map, image_axes, polylines, widened

GRIPPER_RGB = {g: tuple(c / 255.0 for c in rgb) for g, rgb in GRIPPERS.items()}  # the views' colours
BACKGROUND_RGB = (0.08, 0.09, 0.11)
JAW_LENGTH_UM = 1500.0  # how much of each jaw is drawn, back from its tip
JAW_THICKNESS_UM = 250.0  # SG-1730-M (the profile's [gripper] jaw_thickness_um)
JAW_HEIGHT_UM = 250.0
SLIDE_THICKNESS_UM = 1000.0  # a microscope slide
HOLDER_MARGIN_UM = 1500.0  # the holder drawn beyond the cameras' fields, where the jaws come in


class View3D(QWidget):
    RENDER_INTERVAL_S = 0.5  # live updates re-render at most at 2 Hz

    def __init__(self, parent=None):
        super().__init__(parent)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.available = False
        self.reason = ""
        self.frames = None  # RigFrames, from set_rig
        self.A = np.diag([1.0, -1.0, 1.0])  # data -> display; SPEC 2's convention (v along +y) until set_rig
        self.camera_axes: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # per camera: e_u, e_v, ray up
        self.poses: dict[str, JawPose] = {}
        self.scene: tuple[list, dict] = ([], {})  # the fibers and grasp points shown (show_scene)
        self.renders = 0  # how many times the view was drawn (the throttle's check)
        self._last_render = 0.0
        self._render_timer = QTimer(self)
        self._render_timer.setSingleShot(True)
        self._render_timer.timeout.connect(self._render_now)
        self.current_preset = "top"
        try:
            import vtk  # noqa: F401
            from vtkmodules.qt.QVTKRenderWindowInteractor import QVTKRenderWindowInteractor

            self.vtk_widget = QVTKRenderWindowInteractor(self)
            layout.addWidget(self.vtk_widget)
            self._setup()
            self.available = True
        except Exception as exc:  # noqa: BLE001 -- no VTK or no OpenGL: say so, keep the app
            self.reason = f"3D view unavailable: {exc}"
            layout.addWidget(QLabel(self.reason + "\n(the camera views and controls work without it)"))
            return
        row = QHBoxLayout()
        for name in ("top", "camera 1", "camera 2"):
            b = QPushButton(name)
            b.clicked.connect(lambda _c=False, n=name: self.preset(n))
            row.addWidget(b)
        layout.addLayout(row)

    # -- coordinates ----------------------------------------------------------
    def to_display(self, points_um) -> np.ndarray:
        return np.atleast_2d(np.asarray(points_um, dtype=float)) @ self.A.T

    def from_display(self, points) -> np.ndarray:
        return np.atleast_2d(np.asarray(points, dtype=float)) @ self.A  # A is orthogonal

    def _setup(self) -> None:
        import vtk

        self.renderer = vtk.vtkRenderer()
        self.renderer.SetBackground(*BACKGROUND_RGB)
        self.window = self.vtk_widget.GetRenderWindow()
        self.software = False  # OpenGL drawn in software (found by warm_up)
        self.window.AddRenderer(self.renderer)
        self.actors: list = []  # the scene's (fibers, grasp points): rebuilt by show_scene
        self.trajectory_actors: list = []
        self.jaw_actors: dict[str, list] = {}
        self.focus_bounds: tuple | None = None  # what the presets frame
        # the axes drawn in 2D along the box's edges from its min corner, x and y on the glass: two or
        # three labels each (as the view's size has room for), in a size that follows the view, so
        # they never run together in a narrow dock
        self.axes = vtk.vtkCubeAxesActor2D()
        self.axes.SetCamera(self.renderer.GetActiveCamera())
        self.axes.SetFlyModeToNone()  # the x, y and z actors along the x, y and z edges from the min corner
        self.axes.SetNumberOfLabels(3)
        self.axes.SetLabelFormat("%.0f")
        self.axes.SetFontFactor(2.0)
        self.axes.SetCornerOffset(0.0)
        self.axes.ScalingOff()  # the text's size from the viewport, not the box's
        self.axes.SetUseRanges(True)
        self.axes.SetZAxisVisibility(False)
        for prop in (self.axes.GetAxisLabelTextProperty(), self.axes.GetAxisTitleTextProperty()):
            prop.ItalicOff()
            prop.ShadowOff()
            prop.SetColor(0.92, 0.92, 0.92)
        self.axes.SetVisibility(False)
        self.renderer.AddViewProp(self.axes)
        self.renderer.AddObserver("StartEvent", self._fit_axes_labels)  # before every draw
        self._label_axes()
        self.holder = vtk.vtkCubeSource()
        holder_mapper = vtk.vtkPolyDataMapper()
        holder_mapper.SetInputConnection(self.holder.GetOutputPort())
        self.holder_actor = vtk.vtkActor()
        self.holder_actor.SetMapper(holder_mapper)
        self.holder_actor.GetProperty().SetColor(0.55, 0.65, 0.8)
        self.holder_actor.GetProperty().SetOpacity(0.22)
        self.holder_actor.SetVisibility(False)
        self.renderer.AddActor(self.holder_actor)
        self.label = vtk.vtkTextActor()
        self.label.GetTextProperty().SetFontSize(13)
        self.label.GetTextProperty().SetColor(0.9, 0.9, 0.9)
        self.label.GetTextProperty().SetVerticalJustificationToTop()
        self.label.GetPositionCoordinate().SetCoordinateSystemToNormalizedViewport()
        self.label.GetPositionCoordinate().SetValue(0.02, 0.97)  # top left: the corner axes are bottom left
        self.renderer.AddViewProp(self.label)
        self.marker = vtk.vtkAxesActor()
        self.orientation = vtk.vtkOrientationMarkerWidget()
        self.orientation.SetOrientationMarker(self.marker)
        self.orientation.SetInteractor(self.vtk_widget)
        self.orientation.SetViewport(0.0, 0.0, 0.18, 0.18)
        self.orientation.EnabledOn()
        self.orientation.InteractiveOff()
        self._orient_marker()

    def _label_axes(self) -> None:
        """Titles and label ranges of the cube axes in N's frame's terms (the display map permutes and
        flips)."""
        for k in range(3):
            j = int(np.argmax(np.abs(self.A[k])))
            getattr(self.axes, f"Set{'XYZ'[k]}Label")(f"{'xyz'[j]} (um)")  # VTK's fonts have no µ

    def _orient_marker(self) -> None:
        """The corner axes show N's frame's x, y, z as drawn."""
        import vtk

        m = vtk.vtkMatrix4x4()
        for r in range(3):
            for c in range(3):
                m.SetElement(r, c, float(self.A[r, c]))
        self.marker.SetUserMatrix(m)

    def set_rig(self, frames, image_shape) -> None:
        """The calibrations: the display map, the camera presets and the sample holder follow from them.
        A slot of the session's ``opened`` (a method: runs on the UI thread)."""
        self.frames = frames
        if not self.available:
            return
        if frames is None or "N" not in frames:  # (a real rig before its calibration)
            self.label.SetInput("no calibration yet:\nthe fibers are placed here\nonce the rig is calibrated")
            self.request_render()
            return
        if self.label.GetInput() and self.label.GetInput().startswith("no calibration yet"):
            self.label.SetInput("")
        f = frames["N"]
        self.camera_axes = [image_axes(P, f.glass_z_um, image_shape) for P in f.matrices]
        self.A = display_map(*self.camera_axes[0][:2])
        self._label_axes()
        self._orient_marker()
        corners = np.vstack([frames.field_on_glass("N", image_shape, k) for k in range(len(f.matrices))])
        lo, hi = corners.min(axis=0)[:2], corners.max(axis=0)[:2]
        self.field_um = (lo, hi)
        self._place_holder(f.glass_z_um, lo - HOLDER_MARGIN_UM, hi + HOLDER_MARGIN_UM)
        self.field_bounds = self._bounds_of(np.array([[*lo, f.glass_z_um], [*hi, f.glass_z_um + 500.0]]))
        if self.focus_bounds is None or not self.actors:
            self.focus_bounds = self.field_bounds
        self._set_axes_bounds(self.focus_bounds)
        for g, pose in list(self.poses.items()):  # jaws drawn before: in the new display map
            self.poses.pop(g)
            self.show_jaws({g: pose})
        self.preset(self.current_preset, render=False)
        self.request_render()

    def _bounds_of(self, points_um, margin_um: float = 0.0) -> tuple:
        d = self.to_display(points_um)
        lo, hi = d.min(axis=0) - margin_um, d.max(axis=0) + margin_um
        return (lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])

    AXIS_MIN_PX = 50  # an axis shorter on the screen has no room for its labels: not drawn
    THREE_LABELS_PX = 140  # both axes this long on the screen: ends and middle labelled, else the ends

    def _fit_axes_labels(self, *_) -> None:
        """Before every draw: as many labels as the axes' lengths on the screen have room for (a
        narrow dock: the ends only), an axis too short for them not drawn."""
        b = self.axes.GetBounds()
        if b is None or b[1] <= b[0]:
            return
        lo = np.array([b[0], b[2], b[4]])
        ends = [lo] + [lo + np.eye(3)[k] * (b[2 * k + 1] - b[2 * k]) for k in range(3)]
        px = []
        for p in ends:
            self.renderer.SetWorldPoint(*p, 1.0)
            self.renderer.WorldToDisplay()
            px.append(np.array(self.renderer.GetDisplayPoint()[:2]))
        lengths = [float(np.linalg.norm(px[k + 1] - px[0])) for k in range(2)]
        self.axes.SetNumberOfLabels(3 if min(lengths) >= self.THREE_LABELS_PX else 2)
        for k, name in enumerate("XY"):
            getattr(self.axes, f"Set{name}AxisVisibility")(lengths[k] >= self.AXIS_MIN_PX)

    def _set_axes_bounds(self, bounds: tuple) -> None:
        # x and y on the glass's plane (the box's bottom): a z edge, short and seen nearly end-on from
        # the top and from the cameras, would pile its labels up (z: the corner marker)
        flat = (*bounds[:4], bounds[4], bounds[4])
        self.axes.SetBounds(*flat)
        ranges = []
        for k in range(3):
            j = int(np.argmax(np.abs(self.A[k])))
            s = self.A[k, j]
            ranges += [s * flat[2 * k], s * flat[2 * k + 1]]
        self.axes.SetRanges(*ranges)
        self.axes.SetVisibility(True)

    def _place_holder(self, glass_z_um: float, lo_xy, hi_xy) -> None:
        """The sample holder: a slide-thick translucent box whose top face is the glass."""
        b = self._bounds_of(np.array([[lo_xy[0], lo_xy[1], glass_z_um - SLIDE_THICKNESS_UM],
                                      [hi_xy[0], hi_xy[1], glass_z_um]]))
        self.holder.SetBounds(*b)
        self.holder.Modified()
        self.holder_actor.SetVisibility(True)
        self.holder_z_um = float(glass_z_um)

    # -- the scene ------------------------------------------------------------
    def show_scene(self, fibers: list[tuple[np.ndarray, float, str]], grasp_points: dict | None = None,
                   glass_z_um: float | None = None) -> None:
        """``fibers``: (centerline (N, 3) µm, width µm, kind); ``grasp_points``: gripper -> (3,) µm."""
        self.scene = (list(fibers), dict(grasp_points or {}))  # what is shown (for checking)
        if not self.available:
            return
        import vtk

        for a in self.actors:
            self.renderer.RemoveActor(a)
        self.actors = []
        bounds = []
        groups: dict[str, list] = {}
        for line, width, kind in fibers:
            if len(line) < 2:
                continue
            line = resample(np.asarray(line, dtype=float), 25.0)  # a point every 25 µm is smooth enough to see
            groups.setdefault(kind, []).append((self.to_display(line), max(float(width) / 2, 2.0)))
            bounds.append(line)
        for kind, lines in groups.items():  # one tube filter and actor per kind: few calls into VTK
            tube = vtk.vtkTubeFilter()
            tube.SetInputData(polylines([ln for ln, _ in lines], [r for _, r in lines]))
            tube.SetVaryRadiusToVaryRadiusByAbsoluteScalar()
            tube.SetNumberOfSides(8)
            mapper = vtk.vtkPolyDataMapper()
            tube.Update()  # the tubes made here, not in the next turn's render
            mapper.SetInputConnection(tube.GetOutputPort())
            mapper.ScalarVisibilityOff()
            actor = vtk.vtkActor()
            actor.SetMapper(mapper)
            actor.GetProperty().SetColor(*((0.35, 0.9, 0.45) if kind == "fiber" else (0.3, 0.85, 0.95)))
            self.renderer.AddActor(actor)
            self.actors.append(actor)
        for g, p in (grasp_points or {}).items():
            s = vtk.vtkSphereSource()
            s.SetCenter(*map(float, self.to_display(p)[0]))
            s.SetRadius(40.0)
            m = vtk.vtkPolyDataMapper()
            m.SetInputConnection(s.GetOutputPort())
            a = vtk.vtkActor()
            a.SetMapper(m)
            a.GetProperty().SetColor(*GRIPPER_RGB.get(g, (1, 1, 1)))
            self.renderer.AddActor(a)
            self.actors.append(a)
        if bounds:
            allp = np.vstack(bounds)
            lo, hi = allp.min(axis=0), allp.max(axis=0)
            z0 = float(glass_z_um) if glass_z_um is not None else float(lo[2])
            if self.frames is None and glass_z_um is not None:  # no rig: the holder under these fibers
                self._place_holder(z0, lo[:2] - 200, hi[:2] + 200)
            box = np.array([[lo[0] - 200, lo[1] - 200, z0], [hi[0] + 200, hi[1] + 200, max(hi[2], z0 + 300)]])
            self.focus_bounds = self._bounds_of(box)
            self._set_axes_bounds(self.focus_bounds)
        else:  # nothing detected: the cameras' field on the glass, if known
            self.focus_bounds = getattr(self, "field_bounds", None)
            if self.focus_bounds is not None:
                self._set_axes_bounds(self.focus_bounds)
            else:
                self.axes.SetVisibility(False)
        self.preset(self.current_preset, render=False)
        self.render_soon()

    def warm_up(self) -> None:
        """Draw a tube once and clear it: the first draw compiles the shaders (half a second in software),
        better at start than in the middle of the operator's work."""
        if not self.available:
            return
        line = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [200.0, 50.0, 0.0]])
        self.show_scene([(line, 20.0, "fiber")], {"N": line[0]}, None)
        self._render_now()
        renderer = next((ln for ln in self.window.ReportCapabilities().splitlines() if "renderer string" in ln), "")
        if any(name in renderer.lower() for name in ("llvmpipe", "softpipe", "swrast")):
            # OpenGL in software (no GPU, or offscreen through OSMesa): no multisampling, which halves
            # the cost of each render on the UI thread
            self.window.SetMultiSamples(0)
            self.software = True
        self.show_scene([], None)

    # -- the jaws -------------------------------------------------------------
    def _jaw_matrices(self, pose: JawPose) -> list:
        """Each jaw's placement: its local x along the approach (the tip at x = 0, the jaw behind it),
        y across (the jaws either side of the tip, apart by the opening), z up."""
        import vtk

        d = self.to_display(pose.direction)[0]
        side = np.cross([0.0, 0.0, 1.0], d)
        side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([0.0, 1.0, 0.0])
        up = np.cross(d, side)
        tip = self.to_display(pose.tip_um)[0]
        out = []
        for s in (-1.0, 1.0):
            centre = tip + s * (pose.opening_um / 2 + JAW_THICKNESS_UM / 2) * side
            m = vtk.vtkMatrix4x4()
            for r in range(3):
                m.SetElement(r, 0, float(d[r]))
                m.SetElement(r, 1, float(side[r]))
                m.SetElement(r, 2, float(up[r]))
                m.SetElement(r, 3, float(centre[r]))
            out.append(m)
        return out

    def _jaw_actors(self, gripper: str) -> list:
        import vtk

        if gripper not in self.jaw_actors:
            actors = []
            for _ in range(2):
                box = vtk.vtkCubeSource()
                box.SetBounds(-JAW_LENGTH_UM, 0.0, -JAW_THICKNESS_UM / 2, JAW_THICKNESS_UM / 2,
                              -JAW_HEIGHT_UM / 2, JAW_HEIGHT_UM / 2)
                mapper = vtk.vtkPolyDataMapper()
                mapper.SetInputConnection(box.GetOutputPort())
                a = vtk.vtkActor()
                a.SetMapper(mapper)
                a.GetProperty().SetColor(*GRIPPER_RGB.get(gripper, (0.8, 0.8, 0.8)))
                a.GetProperty().SetOpacity(0.85)
                self.renderer.AddActor(a)
                actors.append(a)
            self.jaw_actors[gripper] = actors
        return self.jaw_actors[gripper]

    def show_jaws(self, poses: dict[str, JawPose]) -> bool:
        """Move each gripper's jaws to its pose (actors' matrices only); re-render, throttled, only if
        something moved by 0.5 µm or more.  Returns whether anything changed."""
        if not self.available:
            return False
        changed = False
        for g, pose in poses.items():
            old = self.poses.get(g)
            if old is not None and np.linalg.norm(old.tip_um - pose.tip_um) < 0.5 and \
                    np.linalg.norm(old.direction - pose.direction) * JAW_LENGTH_UM < 0.5 and \
                    abs(old.opening_um - pose.opening_um) < 0.5:
                continue
            self.poses[g] = pose
            for actor, m in zip(self._jaw_actors(g), self._jaw_matrices(pose)):
                actor.SetUserMatrix(m)
            changed = True
        if changed:
            self.request_render()
        return changed

    def jaw_tip_positions_um(self, gripper: str) -> np.ndarray:
        """(2, 3) where the two jaw actors' tip ends are drawn, mapped back to N's frame (µm): read off
        the actors, for checking."""
        out = []
        for a in self.jaw_actors[gripper]:
            m = a.GetUserMatrix()
            out.append([m.GetElement(r, 3) for r in range(3)])
        return self.from_display(np.array(out))

    # -- a planned trajectory -------------------------------------------------
    def show_trajectory(self, points_um, validation_um=None, *, label: str = "", common_frame: bool = True) -> None:
        """The positions a calibration run will visit, joined in their order, and the validation cuboid's
        in another colour.  ``common_frame`` False: the points are in a manipulator's own frame, not
        placeable among the rest: the rest is hidden while they are shown."""
        if not self.available:
            return
        import vtk

        self.clear_trajectory(render=False)
        pts = np.asarray(points_um, dtype=float)
        groups = [(pts, (1.0, 0.55, 0.1), True)]
        if validation_um is not None and len(validation_um):
            groups.append((np.asarray(validation_um, dtype=float), (0.75, 0.45, 1.0), False))
        for group, colour, joined in groups:
            shown = self.to_display(group)
            poly = polylines([shown] if joined and len(shown) > 1 else [], points=shown, vertices=True)
            mapper = vtk.vtkPolyDataMapper()
            mapper.SetInputData(poly)
            actor = vtk.vtkActor()
            actor.SetMapper(mapper)
            prop = actor.GetProperty()
            prop.SetColor(*colour)
            prop.SetPointSize(7.0 if joined else 5.0)
            prop.SetRenderPointsAsSpheres(True)
            prop.SetLineWidth(1.5)
            self.renderer.AddActor(actor)
            self.trajectory_actors.append(actor)
        self.trajectory_points = len(pts)
        self._hidden_for_trajectory = []
        if not common_frame:
            for a in [self.holder_actor, *self.actors, *[x for v in self.jaw_actors.values() for x in v]]:
                if a.GetVisibility():
                    a.SetVisibility(False)
                    self._hidden_for_trajectory.append(a)
        self.label.SetInput(label)
        allp = pts if validation_um is None or not len(validation_um) else np.vstack([pts, validation_um])
        self._focus_before_trajectory = self.focus_bounds
        self.focus_bounds = self._bounds_of(allp, margin_um=100.0)
        self._set_axes_bounds(self.focus_bounds)
        self.preset("top")

    def clear_trajectory(self, render: bool = True) -> None:
        if not self.available or not self.trajectory_actors:
            return
        for a in self.trajectory_actors:
            self.renderer.RemoveActor(a)
        self.trajectory_actors = []
        for a in getattr(self, "_hidden_for_trajectory", []):
            a.SetVisibility(True)
        self._hidden_for_trajectory = []
        self.label.SetInput("")
        self.focus_bounds = getattr(self, "_focus_before_trajectory", self.focus_bounds)
        if self.focus_bounds is not None:
            self._set_axes_bounds(self.focus_bounds)
        if render:
            self.preset(self.current_preset, render=False)
            self.request_render()

    # -- the camera -----------------------------------------------------------
    def preset(self, name: str, render: bool = True) -> None:
        """``top``: straight down, the image's u to the right and v down as in camera 1's view;
        ``camera k``: along that camera's line of sight, its image's orientation."""
        if not self.available:
            return
        self.current_preset = name
        if self.focus_bounds is not None:  # framed with room around for the axes' labels and titles
            self.renderer.ResetCamera(*widened(self.focus_bounds, 0.15))
        else:
            self.renderer.ResetCamera()
        cam = self.renderer.GetActiveCamera()
        focal = np.array(cam.GetFocalPoint())
        d = cam.GetDistance()
        k = {"top": 0, "camera 1": 0, "camera 2": 1}[name]
        if k < len(self.camera_axes):
            _e_u, e_v, ray = (self.to_display(v)[0] for v in self.camera_axes[k])
        else:  # no calibration: the SPEC's convention, cameras tilted 15 degrees either side
            e_v = self.to_display([0.0, 1.0, 0.0])[0]
            a = np.radians({"top": 0.0, "camera 1": -15.0, "camera 2": 15.0}[name])
            ray = np.array([np.sin(a), 0.0, np.cos(a)])
        if name == "top":
            ray = np.array([0.0, 0.0, 1.0])
        up = -e_v - np.dot(-e_v, ray) * ray  # v down on the screen
        cam.SetPosition(*(focal + d * ray))
        cam.SetViewUp(*(up / np.linalg.norm(up)))
        self.renderer.ResetCameraClippingRange()
        if render:
            self._render_now()

    # -- drawing --------------------------------------------------------------
    def request_render(self) -> None:
        """Draw soon: at once if the last draw is ``RENDER_INTERVAL_S`` old, else when it will be."""
        if not self.available or self._render_timer.isActive():
            return
        wait_s = self.RENDER_INTERVAL_S - (time.monotonic() - self._last_render)
        self._render_timer.start(max(0, int(1000 * wait_s)))

    def render_soon(self) -> None:
        """Draw at the event loop's next turn: a new scene's building and its drawing are two turns
        of the UI thread, neither long on its own (each under 50 ms while a cycle computes)."""
        if self.available:
            self._render_timer.start(0)

    def _render_now(self) -> None:
        self._render_timer.stop()
        self.window.Render()
        self.renders += 1
        self._last_render = time.monotonic()

    def world_to_screen(self, points_um) -> np.ndarray:
        """(N, 2) where points of N's frame land on the view (VTK display pixels: x right, y up)."""
        out = []
        for p in self.to_display(points_um):
            self.renderer.SetWorldPoint(*map(float, p), 1.0)
            self.renderer.WorldToDisplay()
            out.append(self.renderer.GetDisplayPoint()[:2])
        return np.array(out)

    def rendered_pixels(self) -> int:
        """How many pixels differ from the background (a check that it draws)."""
        if not self.available:
            return 0
        import vtk
        from vtkmodules.util.numpy_support import vtk_to_numpy

        self._render_now()
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(self.window)
        grab.Update()
        img = grab.GetOutput()
        w, h, _ = img.GetDimensions()
        arr = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, -1)
        bg = np.array(BACKGROUND_RGB) * 255
        return int(np.sum(np.abs(arr[..., :3].astype(float) - bg).sum(axis=2) > 30))
