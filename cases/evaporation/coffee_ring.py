"""The coffee-ring flow of a pinned evaporating drop, from a meniscus run's XDMF output.

Usage (after `meniscus run cases/evaporation/pinned45.toml`, whose fields land in
out/evaporation/):
    pvpython --force-offscreen-rendering cases/evaporation/coffee_ring.py \
        out/evaporation/fields.xdmf coffee_ring.png [--time T]

Reads the fields of time T (default: the last) with ParaView's XDMF3 reader and draws the
drop's section in the plane next to the symmetry plane y = 0 (the first row of cells):
the liquid's velocity in the x-z plane as arrows (cells with alpha >= 1/2), its radial
component as colour, the alpha = 1/2 contour as the interface; and the depth-averaged
radial velocity u_r(r) of the liquid below it. Prints the liquid's mean radial velocity
(outward > 0: liquid carried towards the pinned line, Deegan et al. 1997).
"""

import argparse
import os
import sys

import numpy as np


def cells(path, time):
    import paraview.simple as pvs
    from paraview import servermanager
    from vtkmodules.util.numpy_support import vtk_to_numpy

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "../../tests/pvpython"))
    from check_xdmf import grid_of

    reader = pvs.Xdmf3ReaderS(FileName=[os.path.abspath(path)])
    times = reader.TimestepValues
    times = [times] if isinstance(times, (int, float)) else list(times or [0.0])
    t = times[-1] if time is None else time
    src = pvs.CellCenters(Input=pvs.ForceTime(Input=reader, ForcedTime=t, IgnorePipelineTime=1))
    src.UpdatePipeline()
    data = grid_of(servermanager.Fetch(src))
    pd = data.GetPointData()
    x = vtk_to_numpy(data.GetPoints().GetData())
    return t, x, vtk_to_numpy(pd.GetArray("alpha")), vtk_to_numpy(pd.GetArray("U"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("xdmf")
    ap.add_argument("png")
    ap.add_argument("--time", type=float, default=None)
    args = ap.parse_args()
    t, x, alpha, u = cells(args.xdmf, args.time)

    r = np.hypot(x[:, 0], x[:, 1])
    ur = np.where(r > 0, (u[:, 0] * x[:, 0] + u[:, 1] * x[:, 1]) / np.maximum(r, 1e-300), 0.0)
    mean = float(np.sum(alpha * ur) / np.sum(alpha))
    print("t = %g: the liquid's mean radial velocity %.4g (outward > 0)" % (t, mean))

    # The first row of cells next to y = 0.
    y0 = np.min(x[:, 1])
    row = np.abs(x[:, 1] - y0) < 1e-9 * max(1.0, abs(y0)) + 1e-12
    near = row & (x[:, 0] < 1.4) & (x[:, 2] < 1.1)
    liquid = near & (alpha >= 0.5)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri

    fig, (ax, bx) = plt.subplots(2, 1, figsize=(8, 7.5), gridspec_kw={"height_ratios": [3, 2]})
    tri = mtri.Triangulation(x[near, 0], x[near, 2])
    ax.tricontour(tri, alpha[near], levels=[0.5], colors="k", linewidths=1.5)
    q = ax.quiver(x[liquid, 0], x[liquid, 2], u[liquid, 0], u[liquid, 2], u[liquid, 0],
                  cmap="coolwarm", angles="xy", scale_units="xy")
    fig.colorbar(q, ax=ax, label="radial velocity u_r")
    top = float(np.max(x[liquid, 2])) if np.any(liquid) else 1.0
    ax.set_xlim(0.0, 1.3)
    ax.set_ylim(0.0, 1.3 * top + 0.05)
    ax.set_aspect("equal")
    ax.set_xlabel("r (x at y = %.3g)" % y0)
    ax.set_ylabel("z")
    ax.set_title("pinned evaporating drop at t = %g: the liquid's velocity (alpha = 1/2 contour)" % t,
                 fontsize=10)

    # Depth-averaged radial velocity of the liquid in radial bins.
    inside = alpha > 1e-3
    edges = np.linspace(0.0, 1.0, 11)
    mid, avg = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = inside & (r >= a) & (r < b)
        if np.sum(alpha[sel]) > 0:
            mid.append(0.5 * (a + b))
            avg.append(np.sum(alpha[sel] * ur[sel]) / np.sum(alpha[sel]))
    bx.axhline(0.0, color="grey", linewidth=0.8)
    bx.plot(mid, avg, "o-")
    bx.set_xlabel("r / R")
    bx.set_ylabel("depth-averaged u_r")
    bx.set_title("the liquid's radial velocity averaged over its depth (outward > 0)", fontsize=10)
    fig.tight_layout()
    fig.savefig(args.png, dpi=110)
    print("wrote %s" % args.png)


if __name__ == "__main__":
    main()
