#!/usr/bin/python3
# The peer to beat (issue 6): VTK 9.1's vtkFixedPointVolumeRayCastMapper renders the scenes that
# bench_methods exports, in the same run; times, PSNR against IVIE's reference, and the ratio.
# Depends on: Debian python3-vtk9 and python3-numpy (deploy/install-bench-deps.sh), xvfb-run, and
# the bench_methods program. Run with /usr/bin/python3 (a pyenv python does not see Debian's VTK):
#   xvfb-run -a /usr/bin/python3 bench/vtk_peer.py --bench build/bench/bench_methods --out docs/bench
import argparse
import csv
import glob
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np
import vtk
from vtk.util import numpy_support

# bench_methods' error targets (issue 6): a still frame and a motion frame.
STILL_DB = 40.0
MOTION_DB = 30.0


def read_nrrd(path):
    """The samples of a raw little-endian NRRD as a (z, y, x) array, and its header fields."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"\n\n")
    header = {}
    for line in data[:end].decode().splitlines()[1:]:
        key, _, value = line.partition(":")
        header[key.strip()] = value.strip()
    if header.get("encoding") != "raw" or header.get("endian", "little") != "little":
        sys.exit(f"{path}: only raw little-endian NRRD is supported")
    dtype = {"uint8": np.uint8, "uint16": np.uint16, "float": np.float32}[header["type"]]
    nx, ny, nz = (int(v) for v in header["sizes"].split())
    return np.frombuffer(data[end + 2:], dtype=dtype).reshape(nz, ny, nx), header


def read_png_rgb(path):
    """An 8-bit PNG as an (h, w, 3) array, row 0 at the top (IVIE's convention)."""
    reader = vtk.vtkPNGReader()
    reader.SetFileName(path)
    reader.Update()
    img = reader.GetOutput()
    w, h, _ = img.GetDimensions()
    a = numpy_support.vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, -1)
    return np.flipud(a[:, :, :3]).astype(np.uint8)


def psnr(a, b):
    """PSNR of two 8-bit RGB images, as renderer/metrics computes it (RGB channels, peak 255)."""
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return math.inf if mse == 0 else 10.0 * math.log10(255.0 ** 2 / mse)


class VtkScene:
    """One exported case set up in VTK the way CONTRACT.md reads it (VTK's own conventions)."""

    def __init__(self, case, folder, sample_distance):
        samples, _ = read_nrrd(os.path.join(folder, case["volume"]))
        image = vtk.vtkImageData()
        nx, ny, nz = case["dims"]
        image.SetDimensions(nx, ny, nz)
        image.SetSpacing(*case["spacing"])
        image.SetOrigin(0, 0, 0)  # voxel (i, j, k) at (i sx, j sy, k sz)
        scalars = numpy_support.numpy_to_vtk(samples.ravel(), deep=True)
        image.GetPointData().SetScalars(scalars)
        self.image = image  # VTK keeps a reference too; this one keeps the numpy copy alive

        colors = vtk.vtkColorTransferFunction()
        opacity = vtk.vtkPiecewiseFunction()
        for value, r, g, b, a in case["colormap"]:
            colors.AddRGBPoint(value, r, g, b)
            opacity.AddPoint(value, a)
        prop = vtk.vtkVolumeProperty()
        prop.SetColor(colors)
        prop.SetScalarOpacity(opacity)
        prop.SetInterpolationTypeToLinear()  # trilinear, then classification (post-classification)
        prop.ShadeOff()
        prop.SetScalarOpacityUnitDistance(case["unit"])  # opacity per unit = the smallest spacing

        mapper = vtk.vtkFixedPointVolumeRayCastMapper()
        mapper.SetInputData(image)
        # Full quality on every frame: no interactive down-sampling behind the timer's back.
        mapper.AutoAdjustSampleDistancesOff()
        mapper.SetImageSampleDistance(1.0)
        mapper.SetSampleDistance(sample_distance * case["unit"])
        volume = vtk.vtkVolume()
        volume.SetMapper(mapper)
        volume.SetProperty(prop)

        self.renderer = vtk.vtkRenderer()
        self.renderer.SetBackground(0, 0, 0)
        self.renderer.AddVolume(volume)
        self.window = vtk.vtkRenderWindow()
        self.window.SetOffScreenRendering(1)
        self.window.SetSize(case["width"], case["height"])
        self.window.AddRenderer(self.renderer)

        cam = self.renderer.GetActiveCamera()
        c = case["camera"]
        if c["projection"] == "orthographic":
            cam.ParallelProjectionOn()
        self.renderer.ResetCamera()
        cam.Azimuth(c["azimuth_deg"])
        cam.Elevation(c["elevation_deg"])
        cam.OrthogonalizeViewUp()
        cam.Zoom(c["zoom"])
        self.renderer.ResetCameraClippingRange()

    def close(self):
        """Releases the window and its X connection (xvfb refuses new ones after a few)."""
        self.window.Finalize()
        self.window = None

    def render_ms(self):
        """One full render, in milliseconds."""
        t0 = time.perf_counter()
        self.window.Render()
        return (time.perf_counter() - t0) * 1e3

    def pixels(self):
        """The last frame as an (h, w, 3) array, row 0 at the top."""
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(self.window)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.Update()
        img = grab.GetOutput()
        w, h, _ = img.GetDimensions()
        a = numpy_support.vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, 3)
        return np.flipud(a).astype(np.uint8)


def write_png(path, rgb):
    """An (h, w, 3) array as a PNG."""
    h, w, _ = rgb.shape
    img = vtk.vtkImageData()
    img.SetDimensions(w, h, 1)
    img.GetPointData().SetScalars(numpy_support.numpy_to_vtk(np.flipud(rgb).reshape(-1, 3).copy(), deep=True))
    writer = vtk.vtkPNGWriter()
    writer.SetFileName(path)
    writer.SetInputData(img)
    writer.Write()


def fastest(rows, db):
    """The IVIE row with the smallest median render time among those at >= db, or None."""
    ok = [r for r in rows if float(r["psnr"]) >= db]
    return min(ok, key=lambda r: float(r["render_ms"])) if ok else None


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bench", default="build/bench/bench_methods", help="the bench_methods program")
    ap.add_argument("--work", default="/tmp/ivie_vtk_peer", help="exported scenes, images, IVIE's CSV")
    ap.add_argument("--out", default="docs/bench", help="where vtk_peer.txt / .csv go")
    ap.add_argument("--scene", default="fluo256x256x64")
    ap.add_argument("--look", default="sparse")
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="bench_methods --quick (axis and perspective views)")
    ap.add_argument("--sample-distances", default="1,0.5",
                    help="VTK sample distances in unit distances (1 = VTK's default for unit spacing)")
    ap.add_argument("--skip-ivie", action="store_true", help="reuse WORK/ivie.csv and the exported cases")
    args = ap.parse_args()

    os.makedirs(args.work, exist_ok=True)
    ivie_csv = os.path.join(args.work, "ivie.csv")
    if not args.skip_ivie:
        cmd = [args.bench, "--scene", args.scene, "--look", args.look, "--size", str(args.size),
               "--reps", str(args.reps), "--export-peer", args.work, "--csv", ivie_csv]
        if args.quick:
            cmd.append("--quick")
        print("#", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, stdout=sys.stderr)
    with open(ivie_csv) as f:
        ivie_rows = list(csv.DictReader(f))

    lines = [f"# VTK {vtk.vtkVersion.GetVTKVersion()} vtkFixedPointVolumeRayCastMapper vs IVIE, "
             f"{args.size}x{args.size}, median of {args.reps}; CPU: {cpu_model()}, {os.cpu_count()} cores",
             f"# IVIE still = fastest setting at PSNR >= {STILL_DB:g} dB vs reference; "
             f"motion = fastest at >= {MOTION_DB:g} dB; ratio = IVIE still / VTK",
             f"{'case':34} {'vtk_sd':>6} {'vtk_ms':>8} {'vtk_psnr':>8} {'ivie_still':>22} {'still_ms':>8} "
             f"{'ratio':>6} {'ivie_motion':>22} {'motion_ms':>9}"]
    out_rows = []
    distances = [float(x) for x in args.sample_distances.split(",")]
    for path in sorted(glob.glob(os.path.join(args.work, f"{args.scene}_{args.look}_*.json"))):
        with open(path) as f:
            case = json.load(f)
        rows = [r for r in ivie_rows if r["scene"] == case["scene"] and r["look"] == case["look"]
                and r["view"] == case["view"]]
        still, motion = fastest(rows, STILL_DB), fastest(rows, MOTION_DB)
        reference = read_png_rgb(os.path.join(args.work, case["reference"]))
        for sd in distances:
            scene = VtkScene(case, args.work, sd)
            scene.render_ms()  # warm-up: VTK builds its min-max volume and tables here
            times = [scene.render_ms() for _ in range(args.reps)]
            rgb = scene.pixels()
            scene.close()
            write_png(os.path.join(args.work, f"{case['case']}_vtk_sd{sd:g}.png"), rgb)
            vtk_ms = statistics.median(times)
            db = psnr(rgb, reference)
            row = {"case": case["case"], "vtk_sample_distance": sd, "vtk_ms": round(vtk_ms, 2),
                   "vtk_psnr_vs_reference": round(db, 2),
                   "ivie_still": f"{still['method']}/{still['quality']}" if still else "",
                   "ivie_still_ms": float(still["render_ms"]) if still else "",
                   "ivie_still_psnr": float(still["psnr"]) if still else "",
                   "ratio_still_over_vtk": round(float(still["render_ms"]) / vtk_ms, 3) if still else "",
                   "ivie_motion": f"{motion['method']}/{motion['quality']}" if motion else "",
                   "ivie_motion_ms": float(motion["render_ms"]) if motion else "",
                   "ivie_motion_psnr": float(motion["psnr"]) if motion else ""}
            out_rows.append(row)
            lines.append(f"{case['case']:34} {sd:6g} {vtk_ms:8.1f} {db:8.2f} {row['ivie_still']:>22} "
                         f"{float(row['ivie_still_ms'] or 'nan'):8.1f} {float(row['ratio_still_over_vtk'] or 'nan'):6.3f} "
                         f"{row['ivie_motion']:>22} {float(row['ivie_motion_ms'] or 'nan'):9.1f}")
            print(lines[-1], flush=True)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "vtk_peer.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(os.path.join(args.out, "vtk_peer.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(out_rows[0].keys()) if out_rows else ["case"])
        w.writeheader()
        w.writerows(out_rows)
    print(f"# wrote {args.out}/vtk_peer.txt and .csv; images in {args.work}")


if __name__ == "__main__":
    main()
