"""The 3D view (VTK): fiber centerlines as tubes of their width, grasp points,
the glass, axes with a µm scale; presets top / camera 1 / camera 2.

Without a working OpenGL (or without VTK) it shows a message instead and
the rest of the application works."""

from __future__ import annotations

import numpy as np
from PySide6.QtWidgets import QHBoxLayout, QLabel, QPushButton, QVBoxLayout, QWidget

GRIPPER_RGB = {"N": (1.0, 0.3, 0.3), "S": (0.3, 0.6, 1.0), "W": (1.0, 0.8, 0.15)}


class View3D(QWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.available = False
        self.reason = ""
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

    def _setup(self) -> None:
        import vtk

        self.renderer = vtk.vtkRenderer()
        self.renderer.SetBackground(0.08, 0.09, 0.11)
        self.window = self.vtk_widget.GetRenderWindow()
        self.window.AddRenderer(self.renderer)
        self.actors: list = []
        self.axes = vtk.vtkCubeAxesActor()
        self.axes.SetCamera(self.renderer.GetActiveCamera())
        self.axes.SetXTitle("x (um)")  # VTK's fonts have no µ
        self.axes.SetYTitle("y (um)")
        self.axes.SetZTitle("z (um)")
        self.axes.SetLabelScaling(False, 0, 0, 0)  # plain µm on the labels, no x10^3
        self.axes.SetScreenSize(7.0)  # smaller labels: the dock is narrow
        self.axes.SetXLabelFormat("%.0f")
        self.axes.SetYLabelFormat("%.0f")
        self.axes.SetZLabelFormat("%.0f")
        self.renderer.AddActor(self.axes)
        marker = vtk.vtkAxesActor()
        self.orientation = vtk.vtkOrientationMarkerWidget()
        self.orientation.SetOrientationMarker(marker)
        self.orientation.SetInteractor(self.vtk_widget)
        self.orientation.SetViewport(0.0, 0.0, 0.18, 0.18)
        self.orientation.EnabledOn()
        self.orientation.InteractiveOff()

    def show_scene(self, fibers: list[tuple[np.ndarray, float, str]], grasp_points: dict | None = None,
                   glass_z_um: float | None = None) -> None:
        """``fibers``: (centerline (N, 3) µm, width µm, kind); ``grasp_points``: gripper -> (3,) µm."""
        if not self.available:
            return
        import vtk

        for a in self.actors:
            self.renderer.RemoveActor(a)
        self.actors = []
        bounds = []
        from fibrobot_core.stereo.curves import resample

        for line, width, kind in fibers:
            if len(line) < 2:
                continue
            line = resample(np.asarray(line, dtype=float), 25.0)  # a point every 25 µm is smooth enough to see
            pts = vtk.vtkPoints()
            for p in line:
                pts.InsertNextPoint(*map(float, p))
            poly = vtk.vtkPolyLineSource()
            poly.SetNumberOfPoints(len(line))
            for i, p in enumerate(line):
                poly.SetPoint(i, *map(float, p))
            tube = vtk.vtkTubeFilter()
            tube.SetInputConnection(poly.GetOutputPort())
            tube.SetRadius(max(float(width) / 2, 2.0))
            tube.SetNumberOfSides(8)
            mapper = vtk.vtkPolyDataMapper()
            mapper.SetInputConnection(tube.GetOutputPort())
            actor = vtk.vtkActor()
            actor.SetMapper(mapper)
            actor.GetProperty().SetColor(*((0.35, 0.9, 0.45) if kind == "fiber" else (0.3, 0.85, 0.95)))
            self.renderer.AddActor(actor)
            self.actors.append(actor)
            bounds.append(line)
        for g, p in (grasp_points or {}).items():
            s = vtk.vtkSphereSource()
            s.SetCenter(*map(float, p))
            s.SetRadius(40.0)
            m = vtk.vtkPolyDataMapper()
            m.SetInputConnection(s.GetOutputPort())
            a = vtk.vtkActor()
            a.SetMapper(m)
            a.GetProperty().SetColor(*GRIPPER_RGB.get(g, (1, 1, 1)))
            self.renderer.AddActor(a)
            self.actors.append(a)
        self.axes.SetVisibility(bool(bounds))
        if bounds:
            allp = np.vstack(bounds)
            lo, hi = allp.min(axis=0), allp.max(axis=0)
            z0 = float(glass_z_um) if glass_z_um is not None else float(lo[2])
            plane = vtk.vtkPlaneSource()
            plane.SetOrigin(lo[0] - 200, lo[1] - 200, z0)
            plane.SetPoint1(hi[0] + 200, lo[1] - 200, z0)
            plane.SetPoint2(lo[0] - 200, hi[1] + 200, z0)
            pm = vtk.vtkPolyDataMapper()
            pm.SetInputConnection(plane.GetOutputPort())
            glass = vtk.vtkActor()
            glass.SetMapper(pm)
            glass.GetProperty().SetColor(0.25, 0.28, 0.35)
            glass.GetProperty().SetOpacity(0.5)
            self.renderer.AddActor(glass)
            self.actors.append(glass)
            self.axes.SetBounds(lo[0] - 200, hi[0] + 200, lo[1] - 200, hi[1] + 200, z0, max(hi[2], z0 + 300))
        self.preset("top", render=False)
        self.window.Render()

    def warm_up(self) -> None:
        """Draw a tube once and clear it: the first draw compiles the shaders (half a second in software),
        better at start than in the middle of the operator's work."""
        if not self.available:
            return
        line = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [200.0, 50.0, 0.0]])
        self.show_scene([(line, 20.0, "fiber")], {"N": line[0]}, 0.0)
        self.show_scene([], None)

    def preset(self, name: str, render: bool = True) -> None:
        if not self.available:
            return
        self.renderer.ResetCamera()
        cam = self.renderer.GetActiveCamera()
        fx, fy, fz = cam.GetFocalPoint()
        d = cam.GetDistance()
        tilt = {"top": 0.0, "camera 1": -15.0, "camera 2": 15.0}[name]
        a = np.radians(tilt)
        cam.SetPosition(fx + d * np.sin(a), fy, fz + d * np.cos(a))
        cam.SetViewUp(0.0, -1.0, 0.0)  # north (smaller y) at the top, as in the camera views
        self.renderer.ResetCameraClippingRange()
        if render:
            self.window.Render()

    def rendered_pixels(self) -> int:
        """How many pixels differ from the background (a check that it draws)."""
        if not self.available:
            return 0
        import vtk
        from vtkmodules.util.numpy_support import vtk_to_numpy

        self.window.Render()
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(self.window)
        grab.Update()
        img = grab.GetOutput()
        w, h, _ = img.GetDimensions()
        arr = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, -1)
        bg = np.array([0.08, 0.09, 0.11]) * 255
        return int(np.sum(np.abs(arr[..., :3].astype(float) - bg).sum(axis=2) > 30))
