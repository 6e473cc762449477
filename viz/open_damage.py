"""Open a pdfatigue fatigue run's damage.pvd in ParaView: deformed sheet coloured by damage.

    paraview --script=viz/open_damage.py                      # GUI, opens out/main/damage.pvd
    pvpython viz/open_damage.py [DIR/damage.pvd] [--screenshot FILE.png] [--time N | --last]
                                [--size W H] [--interact]

The pipeline: PVDReader (the collection's timesteps are cycle counts N, so the time slider
reads cycles) -> WarpByVector on `displacement` (scale 1: the VTU points are at reference
positions) -> points drawn as discs of the grid spacing, coloured by `damage` on a fixed 0..1
scale, with a colour bar and an "N = ... cycles, da = ... mm" annotation.
Without an argument the .pvd is out/main/damage.pvd (relative to the current folder, else to
the repository this script is in); the GUI's --script cannot pass arguments, so set
PDFATIGUE_PVD=path/damage.pvd to open another run there.
With --screenshot (pvpython, no GUI needed) it renders the chosen time (default: the last
one) to a PNG and exits; --interact opens pvpython's own render window instead.
"""

import argparse
import os
import sys

from paraview.simple import (AnnotateTimeFilter, ColorBy, GetActiveViewOrCreate,
                             GetAnimationScene, GetColorTransferFunction,
                             GetOpacityTransferFunction, GetScalarBar, GetTimeKeeper,
                             PVDReader, PythonAnnotation, Render, ResetCamera, SaveScreenshot,
                             SetActiveSource, Show, WarpByVector)
from paraview import servermanager

DEFAULT_PVD = os.path.join("out", "main", "damage.pvd")


def default_pvd():
    env = os.environ.get("PDFATIGUE_PVD")
    if env:
        return env
    if os.path.isfile(DEFAULT_PVD):
        return DEFAULT_PVD
    try:  # __file__ is not defined under every ParaView entry point
        repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        cand = os.path.join(repo, DEFAULT_PVD)
        if os.path.isfile(cand):
            return cand
    except NameError:
        pass
    return DEFAULT_PVD


def parse_args():
    ap = argparse.ArgumentParser(prog="open_damage.py", description=__doc__.split("\n")[0])
    ap.add_argument("pvd", nargs="?", default=None,
                    help=f"the run's damage.pvd (default {DEFAULT_PVD}, or $PDFATIGUE_PVD)")
    ap.add_argument("--screenshot", metavar="FILE.png", help="render to a PNG and exit")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--time", type=float, metavar="N",
                   help="cycle count to show (the nearest timestep)")
    g.add_argument("--last", action="store_true", help="show the last timestep (default)")
    g.add_argument("--first", action="store_true", help="show the first timestep")
    ap.add_argument("--size", type=int, nargs=2, default=[1600, 700], metavar=("W", "H"),
                    help="screenshot size in pixels (default 1600 700)")
    ap.add_argument("--info", action="store_true",
                    help="load the data, print its timesteps, arrays and deformed bounds, and "
                         "exit without rendering (works without a display)")
    ap.add_argument("--interact", action="store_true",
                    help="pvpython only: open an interactive render window at the end")
    # the ParaView GUI may leave its own arguments in sys.argv: ignore what is not ours
    args, _unknown = ap.parse_known_args(sys.argv[1:])
    return args


def print_info(pvd, reader, warp, times):
    print(f"open_damage.py: {pvd}: {len(times)} timesteps, N = {times[0]:g} .. {times[-1]:g} cycles")
    for t in (times[0], times[-1]):
        warp.UpdatePipeline(t)
        pinfo = warp.GetPointDataInformation()
        names = [pinfo.GetArray(i).GetName() for i in range(pinfo.GetNumberOfArrays())]
        dmg = pinfo.GetArray("damage").GetRange() if "damage" in names else None
        b = warp.GetDataInformation().GetBounds()
        print(f"  N = {t:g}: {warp.GetDataInformation().GetNumberOfPoints()} points, "
              f"arrays {', '.join(names)}; damage {dmg}; deformed x {1e3 * b[0]:.2f}..{1e3 * b[1]:.2f}"
              f" mm, y {1e3 * b[2]:.2f}..{1e3 * b[3]:.2f} mm")


def version():
    pm = servermanager.vtkSMProxyManager
    return (pm.GetVersionMajor(), pm.GetVersionMinor())


def fit_camera(view, source, size):
    """Parallel projection framing the deformed sheet: it fills the frame's width or height
    (whichever binds), with a 20 % margin."""
    b = source.GetDataInformation().GetBounds()
    w, h = max(b[1] - b[0], 1e-12), max(b[3] - b[2], 1e-12)
    cx, cy = 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])
    view.CameraParallelProjection = 1
    view.CameraFocalPoint = [cx, cy, 0.0]
    view.CameraPosition = [cx, cy, 4.0 * max(w, h)]
    view.CameraViewUp = [0.0, 1.0, 0.0]
    view.CameraParallelScale = 0.6 * max(h, w * size[1] / size[0])


def main():
    args = parse_args()
    pvd = args.pvd or default_pvd()
    if not os.path.isfile(pvd):
        sys.stderr.write(f"open_damage.py: error: no such file: {pvd}\n"
                         "  (give the run's damage.pvd, e.g. out/main/damage.pvd after `make run`)\n")
        sys.exit(2)
    pvd = os.path.abspath(pvd)

    reader = PVDReader(registrationName=os.path.basename(os.path.dirname(pvd)) + "/damage.pvd",
                       FileName=pvd)
    reader.UpdatePipeline()
    times = list(reader.TimestepValues) if reader.TimestepValues else []
    if not times:
        times = [0.0]
    if reader.GetPointDataInformation().GetArray("displacement") is None:
        sys.stderr.write(f"open_damage.py: error: {pvd}: no point array 'displacement'\n")
        sys.exit(2)

    warp = WarpByVector(registrationName="deformed", Input=reader)
    warp.Vectors = ["POINTS", "displacement"]
    warp.ScaleFactor = 1.0

    if args.info:
        print_info(pvd, reader, warp, times)
        return

    view = GetActiveViewOrCreate("RenderView")
    disp = Show(warp, view)
    # The VTUs carry quads over the point grid (none across a broken bond): the Surface view is
    # the deformed sheet with the crack open.
    disp.SetRepresentationType("Surface")
    ColorBy(disp, ("POINTS", "damage"))
    lut = GetColorTransferFunction("damage")
    try:
        lut.ApplyPreset("Viridis (matplotlib)", True)
    except Exception:
        pass
    lut.AutomaticRescaleRangeMode = "Never"
    lut.RescaleTransferFunction(0.0, 1.0)
    GetOpacityTransferFunction("damage").RescaleTransferFunction(0.0, 1.0)
    disp.SetScalarBarVisibility(view, True)
    bar = GetScalarBar(lut, view)
    bar.Title = "damage"
    bar.ComponentTitle = ""
    bar.RangeLabelFormat = "%-#.1f"

    # annotations: cycles from the time, da from the VTU field data
    ann = AnnotateTimeFilter(registrationName="cycles", Input=reader)
    ann.Format = "N = {time:.0f} cycles" if version() >= (5, 10) else "N = %.0f cycles"
    ann_disp = Show(ann, view)
    ann_disp.WindowLocation = "Upper Left Corner"
    ann_disp.FontSize = 20
    try:
        da = PythonAnnotation(registrationName="crack extension", Input=reader)
        da.ArrayAssociation = "Field Data"
        da.Expression = "'da = %.2f mm' % (crack_extension_mm[0])"
        da_disp = Show(da, view)
        da_disp.WindowLocation = "Upper Right Corner"
        da_disp.FontSize = 20
    except Exception as e:  # an older ParaView without PythonAnnotation: cycles only
        sys.stderr.write(f"open_damage.py: no da annotation ({e})\n")

    # time slider on the collection's timesteps (= cycles N)
    scene = GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    if args.time is not None:
        t = min(times, key=lambda x: abs(x - args.time))
    elif args.first:
        t = times[0]
    else:
        t = times[-1]
    scene.AnimationTime = t
    try:
        GetTimeKeeper().Time = t
    except Exception:
        pass

    view.InteractionMode = "2D"
    view.OrientationAxesVisibility = 0
    view.Background = [1.0, 1.0, 1.0]
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    for d in [ann_disp] + ([da_disp] if "da_disp" in locals() else []):
        d.Color = [0.0, 0.0, 0.0]
    bar.TitleColor = bar.LabelColor = [0.0, 0.0, 0.0]
    SetActiveSource(warp)
    ResetCamera(view)
    fit_camera(view, warp, args.size)
    Render(view)
    print(f"open_damage.py: {pvd}: {len(times)} timesteps, N = {times[0]:g} .. {times[-1]:g} "
          f"cycles; showing N = {t:g}")

    if args.screenshot:
        out = os.path.abspath(args.screenshot)
        view.ViewSize = list(args.size)
        fit_camera(view, warp, args.size)
        Render(view)
        SaveScreenshot(out, view, ImageResolution=list(args.size), TransparentBackground=0)
        print(f"open_damage.py: wrote {out}")
    elif args.interact:
        from paraview.simple import Interact
        Interact(view)


main()
