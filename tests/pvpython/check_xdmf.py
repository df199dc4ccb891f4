"""Checks an XDMF series written by meniscus (src/io/xdmf.rs) the way ParaView reads it.

Usage:
    pvpython --force-offscreen-rendering check_xdmf.py FILE.xdmf --cells N \
        --field NAME --min A --max B [--tol T] [--time T] [--steps K] [--volume V]

Opens FILE.xdmf with ParaView's XDMF3 reader (Xdmf3ReaderS), reads the last time step
(or --time), and checks that
  - the dataset has N cells, every one a VTK cell (a reader that does not understand the
    topology returns zero cells without an error),
  - the cell array NAME exists and its range (the magnitude range for vectors, as ParaView
    shows it) is [A, B] within T (absolute, default 1e-9),
  - the dataset read is the one of the requested time step,
  - optionally: the series has K time steps (--steps) and the cells' total volume is V
    within T relative and every cell's volume positive (--volume; catches inside-out or
    malformed polyhedra).
Prints one JSON line with what was found; exits 1 with a message on a mismatch or a
read failure (2 for bad arguments, from argparse).
"""

import argparse
import json
import math
import os
import sys


def fail(message, found=None):
    out = {"ok": False, "error": message}
    if found:
        out.update(found)
    print(json.dumps(out))
    print("check_xdmf: " + message, file=sys.stderr)
    sys.exit(1)


def precheck(path):
    """Parses the XML and checks the heavy-data files exist: ParaView's reader aborts the
    whole process (SIGABRT) on malformed XML instead of raising."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        fail("%s: not readable XML: %s" % (path, e))
    if root.tag != "Xdmf":
        fail("%s: root element is <%s>, not <Xdmf>" % (path, root.tag))
    base = os.path.dirname(path)
    for item in root.iter("DataItem"):
        if item.get("Format") == "HDF" and item.text:
            h5 = item.text.strip().split(":", 1)[0]
            h5 = h5 if os.path.isabs(h5) else os.path.join(base, h5)
            if not os.path.isfile(h5):
                fail("%s: refers to %s, which does not exist" % (path, h5))


def grid_of(data):
    """The first non-empty leaf dataset of a (possibly nested) multiblock."""
    if data is None:
        return None
    if data.IsA("vtkMultiBlockDataSet") or data.IsA("vtkPartitionedDataSetCollection"):
        n = data.GetNumberOfBlocks() if data.IsA("vtkMultiBlockDataSet") else data.GetNumberOfPartitionedDataSets()
        for i in range(n):
            block = data.GetBlock(i) if data.IsA("vtkMultiBlockDataSet") else data.GetPartitionedDataSet(i)
            leaf = grid_of(block)
            if leaf is not None:
                return leaf
        return None
    if data.IsA("vtkPartitionedDataSet"):
        for i in range(data.GetNumberOfPartitions()):
            leaf = grid_of(data.GetPartition(i))
            if leaf is not None:
                return leaf
        return None
    return data


def cell_volumes(data):
    """Volume of every cell by the divergence theorem over its faces, each face split into
    triangles about its vertex mean: exact for planar faces, and for warped faces the
    same split as meniscus's geometry. (ParaView's CellSize filter tetrahedralises
    polyhedra with a Delaunay step that gives 0 for some pyramids with a square base, and
    splits warped faces differently.) Negative for a cell whose faces point inwards."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    import numpy as np

    volumes = []
    for i in range(data.GetNumberOfCells()):
        cell = data.GetCell(i)
        v = 0.0
        for k in range(cell.GetNumberOfFaces()):
            x = vtk_to_numpy(cell.GetFace(k).GetPoints().GetData()).astype(float)
            c = x.mean(axis=0)
            y = np.roll(x, -1, axis=0)
            v += float(np.einsum("j,ij->", c, np.cross(x - c, y - c))) / 6.0
        volumes.append(v)
    return volumes


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("file")
    ap.add_argument("--cells", type=int, required=True, help="expected number of cells")
    ap.add_argument("--field", required=True, help="cell array to check")
    ap.add_argument("--min", type=float, required=True, dest="lo")
    ap.add_argument("--max", type=float, required=True, dest="hi")
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--time", type=float, default=None, help="time to read (default: last)")
    ap.add_argument("--steps", type=int, default=None, help="expected number of time steps")
    ap.add_argument("--volume", type=float, default=None, help="expected total cell volume")
    args = ap.parse_args()

    path = os.path.abspath(args.file)
    if not os.path.isfile(path):
        fail("%s: no such file" % path)
    precheck(path)

    try:
        from paraview import servermanager
        import paraview.simple as pvs
    except ImportError as e:
        fail("cannot import paraview (run with pvpython): %s" % e)

    found = {"file": path}
    try:
        reader = pvs.Xdmf3ReaderS(FileName=[path])
        raw_times = reader.TimestepValues
        # A single time step comes back as a bare float, none as None.
        if raw_times is None:
            times = []
        elif isinstance(raw_times, (float, int)):
            times = [float(raw_times)]
        else:
            times = list(raw_times)
        found["steps"] = len(times)
        found["times"] = [times[0], times[-1]] if times else []
        t = args.time if args.time is not None else (times[-1] if times else None)
        source = reader
        if t is not None:
            # Fetch ignores the reader's pipeline time: force the step explicitly.
            source = pvs.ForceTime(Input=reader, ForcedTime=t, IgnorePipelineTime=1)
        source.UpdatePipeline()
        data = grid_of(servermanager.Fetch(source))
    except Exception as e:  # ParaView raises many kinds; report them all the same way
        fail("%s: reading failed: %s" % (path, e), found)
    if data is None:
        fail("%s: the reader returned no dataset" % path, found)

    from vtkmodules.vtkCommonDataModel import vtkDataObject

    info = data.GetInformation()
    data_time = info.Get(vtkDataObject.DATA_TIME_STEP()) if info.Has(vtkDataObject.DATA_TIME_STEP()) else None
    n_cells = data.GetNumberOfCells()
    found.update({"time": data_time, "cells": n_cells, "points": data.GetNumberOfPoints()})
    cell_types = sorted({data.GetCellType(i) for i in range(n_cells)})
    found["cell_types"] = cell_types

    if t is not None and (data_time is None or abs(data_time - t) > 1e-12 * max(1.0, abs(t))):
        fail("%s: read time %s, asked for %s" % (path, data_time, t), found)
    if n_cells != args.cells:
        fail("%s: %d cells, expected %d" % (path, n_cells, args.cells), found)
    if n_cells > 0 and 0 in cell_types:
        fail("%s: empty (VTK type 0) cells: the topology was not understood" % path, found)

    arrays = data.GetCellData()
    names = [arrays.GetArrayName(i) for i in range(arrays.GetNumberOfArrays())]
    found["cell_arrays"] = names
    array = arrays.GetArray(args.field)
    if array is None:
        fail("%s: no cell array %r (found %s)" % (path, args.field, names), found)
    if array.GetNumberOfTuples() != n_cells:
        fail("%s: array %r has %d tuples for %d cells" % (path, args.field, array.GetNumberOfTuples(), n_cells), found)
    # Component -1: the magnitude range for vectors; the value range for scalars.
    lo, hi = array.GetRange(-1 if array.GetNumberOfComponents() > 1 else 0)
    found.update({"field": args.field, "components": array.GetNumberOfComponents(), "min": lo, "max": hi})

    if args.volume is not None:
        volumes = cell_volumes(data)
        found["volume"] = math.fsum(volumes)
        found["min_cell_volume"] = min(volumes) if volumes else None

    if args.steps is not None and len(times) != args.steps:
        fail("%s: %d time steps, expected %d" % (path, len(times), args.steps), found)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        fail("%s: %r has a non-finite range [%s, %s]" % (path, args.field, lo, hi), found)
    if abs(lo - args.lo) > args.tol or abs(hi - args.hi) > args.tol:
        fail("%s: %r range [%.17g, %.17g], expected [%.17g, %.17g] within %g"
             % (path, args.field, lo, hi, args.lo, args.hi, args.tol), found)
    if args.volume is not None:
        v = found["volume"]
        if abs(v - args.volume) > args.tol * max(1.0, abs(args.volume)):
            fail("%s: total volume %.17g, expected %.17g" % (path, v, args.volume), found)
        if found["min_cell_volume"] is not None and found["min_cell_volume"] <= 0.0:
            fail("%s: a cell has volume %g <= 0 (inside-out faces?)" % (path, found["min_cell_volume"]), found)

    found["ok"] = True
    print(json.dumps(found))


def guarded():
    """Runs main() in a forked child: ParaView's XDMF reader kills the process (SIGSEGV,
    SIGABRT) on some malformed files, e.g. a DataItem smaller than its dataset; the parent
    turns that into a normal failure."""
    sys.stdout.flush()
    pid = os.fork()
    if pid == 0:
        code = 0
        try:
            main()
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        except BaseException as e:  # report, never fall back into the parent's code
            print("check_xdmf: unexpected error: %r" % (e,), file=sys.stderr)
            code = 1
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        fail("%s: ParaView crashed reading it (signal %d): malformed heavy data, e.g. a "
             "DataItem whose Dimensions do not match its HDF5 dataset"
             % (os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else "?", sig))
    sys.exit(os.WEXITSTATUS(status))


if __name__ == "__main__":
    guarded()
