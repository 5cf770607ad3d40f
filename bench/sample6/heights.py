#!/usr/bin/python3
"""How high is a deposited sample? n, e and e* under three definitions of its height.

Usage: /usr/bin/python3 bench/sample6/heights.py DEPOSITION_RESULT_H5 [--slice M]

Table 1 gives each sample's h0 without saying how it was measured, and n, e and e*
all follow from N / (A h0). The engine's `packing_height` is the highest point of
any shell's skin (where a top plate lowered onto the sample would first touch):
one protruding shell raises it by up to a shell diameter. This script reads the
final state of a deposition's result.h5 and prints the height, n, e and e* with:

  top      the engine's packing_height (highest skin point; the summary's value);
  columns  the mean, over square columns of side 2 R_ext whose centres lie inside
           the mould, of the highest skin point in each column (a rough surface
           averaged);
  profile  where the solid fraction, in horizontal slices of --slice m (default
           2 mm), first falls below half its bulk value (its mean between 20 % and
           80 % of the highest point); each sector's volume spread evenly over its
           vertical extent.

Needs h5py (Debian: python3-h5py, hence /usr/bin/python3) and numpy.
"""
import json
import math
import sys

try:
    import h5py
    import numpy as np
except ImportError as err:  # pragma: no cover
    sys.exit("heights.py: %s (Debian: apt-get install python3-h5py; run with /usr/bin/python3)" % err)


def rotate(q, v):
    """Rotate the rows of v (k x 3) by the unit quaternion q = (w, x, y, z)."""
    w, u = q[0], np.asarray(q[1:])
    t = 2 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def main(argv):
    args = [a for a in argv[1:]]
    slice_m = 0.002
    if "--slice" in args:
        i = args.index("--slice")
        try:
            slice_m = float(args[i + 1])
        except (IndexError, ValueError):
            sys.exit("heights.py: --slice needs a length in m")
        del args[i:i + 2]
    if len(args) != 1:
        sys.exit(__doc__)
    f = h5py.File(args[0], "r")
    spec = json.loads(f.attrs["spec"])
    summary = json.loads(f.attrs["summary"]) if "summary" in f.attrs else {}
    shell = spec["shell"]
    R = spec["deposition"]["mould_diameter"] / 2
    area = math.pi * R * R
    r, Rext, L = shell["rounding_radius"], shell["outer_radius"], shell["length"]
    x = f["final/position"][:]
    q = f["final/orientation"][:]
    vol = f["bodies/volume"][:]
    shape = f["bodies/shape"][:]
    cluster = f["final/cluster"][:]
    shapes = {int(k): f["bodies/shapes"][k]["vertices"][:] for k in f["bodies/shapes"]}
    N = int(cluster.max()) + 1
    Vs = float(vol.sum()) / N              # solid volume of one shell (m^3)
    Vcyl = math.pi * Rext * Rext * L       # its enclosing cylinder (m^3)

    # Vertical extent of every sector's skin, and its highest skin point's (x, y).
    zlo = np.empty(len(x))
    zhi = np.empty(len(x))
    top_xy = np.empty((len(x), 2))
    for b in range(len(x)):
        w = x[b] + rotate(q[b], shapes[int(shape[b])])
        k = int(np.argmax(w[:, 2]))
        zlo[b], zhi[b] = w[:, 2].min() - r, w[k, 2] + r
        top_xy[b] = w[k, :2]
    bottom = 0.0  # the mould's bottom plate is z = 0 (engine/scene/mould.cpp)

    heights = {}
    heights["top"] = float(zhi.max()) - bottom
    side = 2 * Rext
    tops = []
    for i in range(-int(R / side) - 1, int(R / side) + 1):
        for j in range(-int(R / side) - 1, int(R / side) + 1):
            cx, cy = (i + 0.5) * side, (j + 0.5) * side
            if math.hypot(cx, cy) > R:
                continue
            m = ((top_xy[:, 0] >= i * side) & (top_xy[:, 0] < (i + 1) * side)
                 & (top_xy[:, 1] >= j * side) & (top_xy[:, 1] < (j + 1) * side))
            if m.any():
                tops.append(float(zhi[m].max()))
    heights["columns"] = float(np.mean(tops)) - bottom
    edges = np.arange(bottom, heights["top"] + slice_m, slice_m)
    solid = np.zeros(len(edges) - 1)
    for b in range(len(x)):
        lo, hi = zlo[b], zhi[b]
        overlap = np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0, None)
        solid += vol[b] * overlap / (hi - lo)
    phi = solid / (area * slice_m)
    mid = 0.5 * (edges[1:] + edges[:-1])
    bulk_sel = (mid > 0.2 * heights["top"]) & (mid < 0.8 * heights["top"])
    bulk = float(phi[bulk_sel].mean())
    h_profile = None
    for k in range(len(phi)):
        if mid[k] > 0.5 * heights["top"] and phi[k] < 0.5 * bulk:
            # linear interpolation of the half-bulk crossing between slice centres
            p0, p1 = phi[k - 1], phi[k]
            h_profile = mid[k - 1] + (p0 - 0.5 * bulk) / (p0 - p1) * (mid[k] - mid[k - 1])
            break
    heights["profile"] = h_profile

    print("%s: N = %d shells, mould D = %.3f m, V_s = %.6g m^3 per shell, %d columns of %.4f m"
          % (args[0], N, 2 * R, Vs, len(tops), side))
    print("bulk solid fraction (20-80 %% of the top) %.4f: n = %.0f /m^3, e = %.4f" % (
        bulk, bulk / Vs, 1 / bulk - 1))
    print("| height | h (m) | n (1/m^3) | e | e* |")
    print("|---|---|---|---|---|")
    for name in ("top", "columns", "profile"):
        h = heights[name]
        if h is None:
            print("| %s | - | - | - | - |" % name)
            continue
        n = N / (area * h)
        print("| %s | %.4f | %.0f | %.4f | %.4f |" % (name, h, n, 1 / (n * Vs) - 1, 1 / (n * Vcyl) - 1))
    if "packing_height" in summary:
        print("engine's packing_height (summary): %.4f m" % summary["packing_height"])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
