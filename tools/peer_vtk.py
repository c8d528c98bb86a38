#!/usr/bin/env python3
"""The peer in the same run: VTK's vtkProjectedTetrahedraMapper (CPU visibility
sort by centroid every frame, projected tetrahedra on OpenGL) timed on the mesh
cellproj's bench draws, at the same size, with the same turning cameras, a frame at a
time when cellproj asks for it (so under `bench --interleave` its frames take their
turn among cellproj's paths).

    python3 tools/peer_vtk.py JOB.json        (what `cellproj bench --peer vtk` runs)

JOB.json: {"mesh": "FILE.vtk", "scalar": "NAME", "size": [W, H], "density": K,
           "tf": [[s, r, g, b, a], ...]}
Then one JSON object a line on stdin, one answer a line on stdout:
  {"camera": {"eye": [x,y,z], "target": [...], "up": [...], "ortho_height": h}}
      -> {"ms": T}   the frame drawn and finished (its centroid sort and draw), in ms
  {"finish": true}
      -> {"renderer": ..., "version": ..., "cells": N, "lit": P}   and the script exits
The first line it prints is {"ready": true} once the mesh is read, or {"error": ...}.
"lit" counts the last frame's lit pixels (a peer that drew nothing must not count as
fast). The opacity is per 1/K of length, as cellproj's density K scales it;
multisampling is off, as in cellproj's single-sample targets.
Needs the `vtk` package (pip install vtk); its off-screen OpenGL context needs no
display with recent wheels (9.4 and later fall back to EGL/OSMesa), an X display
(Xvfb works) with older ones.
"""
import json
import sys
import time


def main():
    job = json.load(open(sys.argv[1]))
    try:
        import vtk
    except ImportError as e:
        print(json.dumps({"error": f"the vtk package is not installed ({e}); pip install vtk"}), flush=True)
        return 2
    reader = vtk.vtkUnstructuredGridReader()
    reader.SetFileName(job["mesh"])
    reader.Update()
    grid = reader.GetOutput()
    grid.GetPointData().SetActiveScalars(job["scalar"])
    color = vtk.vtkColorTransferFunction()
    opacity = vtk.vtkPiecewiseFunction()
    for s, r, g, b, a in job["tf"]:
        color.AddRGBPoint(s, r, g, b)
        opacity.AddPoint(s, a)
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(color)
    prop.SetScalarOpacity(opacity)
    # cellproj's extinction is K·a per unit length: VTK's opacity is per unit distance.
    prop.SetScalarOpacityUnitDistance(1.0 / max(float(job.get("density", 1.0)), 1e-12))
    mapper = vtk.vtkProjectedTetrahedraMapper()
    mapper.SetInputData(grid)
    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)
    ren = vtk.vtkRenderer()
    ren.AddVolume(volume)
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetMultiSamples(0)
    win.AddRenderer(ren)
    w, h = job["size"]
    win.SetSize(w, h)
    cam = ren.GetActiveCamera()
    cam.ParallelProjectionOn()

    def frame(c):
        cam.SetPosition(*c["eye"])
        cam.SetFocalPoint(*c["target"])
        cam.SetViewUp(*c["up"])
        cam.SetParallelScale(c["ortho_height"] / 2.0)
        ren.ResetCameraClippingRange()
        t = time.perf_counter()
        win.Render()
        # Render returns once the frame is submitted; finishing it is part of the cost.
        win.WaitForCompletion()
        return (time.perf_counter() - t) * 1e3

    def say(obj):
        print(json.dumps(obj), flush=True)

    say({"ready": True})
    for line in sys.stdin:
        ask = json.loads(line)
        if "camera" in ask:
            say({"ms": frame(ask["camera"])})
            continue
        # The last frame's lit pixels (the background is black).
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(win)
        grab.ReadFrontBufferOff()
        grab.Update()
        pixels = grab.GetOutput().GetPointData().GetScalars()
        lit = sum(1 for i in range(pixels.GetNumberOfTuples()) if any(pixels.GetTuple(i)[:3]))
        info = win.ReportCapabilities() or ""
        renderer = next((l.split(":", 1)[1].strip() for l in info.splitlines() if "renderer string" in l), "unknown")
        version = next((l.split(":", 1)[1].strip() for l in info.splitlines() if "version string" in l and "OpenGL" in l), "")
        say({"renderer": renderer, "version": version, "cells": grid.GetNumberOfCells(), "lit": lit})
        break
    return 0


if __name__ == "__main__":
    sys.exit(main())
