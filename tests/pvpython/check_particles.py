"""Checks a particle series written by meniscus (src/io/particles.rs) the way ParaView reads it.

Usage:
    pvpython --force-offscreen-rendering check_particles.py FILE.xdmf FRAMES PARTICLES \
        [--times T0,T1,...] [--counts N0,N1,...] [--radius-min A] [--radius-max B] \
        [--speed-max V] [--tol T]

Opens FILE.xdmf with ParaView's XDMF3 reader (Xdmf3ReaderS) and checks that
  - the series has FRAMES time steps, in increasing order (and equal to --times within
    T relative, default 1e-12, if given),
  - the dataset of the last time step is the one of that time and has PARTICLES points,
    each in a vertex cell (the Polyvertex topology was understood),
  - its point arrays `velocity` (3 components) and `radius` (1 component) exist with one
    tuple per point, finite ranges, radii positive, the `id`s are read as 64-bit
    integers, and optionally radii within
    [--radius-min, --radius-max] and speeds (the magnitude range, as ParaView shows it)
    at most --speed-max, all within T relative,
  - optionally: the number of particles of every frame (--counts).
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
    print("check_particles: " + message, file=sys.stderr)
    sys.exit(1)


def floats(text):
    return [float(x) for x in text.split(",") if x.strip()]


def ints(text):
    return [int(x) for x in text.split(",") if x.strip()]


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
    if data.IsA("vtkMultiBlockDataSet"):
        for i in range(data.GetNumberOfBlocks()):
            leaf = grid_of(data.GetBlock(i))
            if leaf is not None:
                return leaf
        return None
    if data.IsA("vtkPartitionedDataSetCollection"):
        for i in range(data.GetNumberOfPartitionedDataSets()):
            leaf = grid_of(data.GetPartitionedDataSet(i))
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


def read_at(pvs, servermanager, reader, t):
    """The dataset of time step `t` and the time it says it is."""
    from vtkmodules.vtkCommonDataModel import vtkDataObject

    # Fetch ignores the reader's pipeline time: force the step explicitly.
    source = pvs.ForceTime(Input=reader, ForcedTime=t, IgnorePipelineTime=1)
    source.UpdatePipeline(t)
    data = grid_of(servermanager.Fetch(source))
    pvs.Delete(source)
    if data is None:
        return None, None
    info = data.GetInformation()
    key = vtkDataObject.DATA_TIME_STEP()
    return data, (info.Get(key) if info.Has(key) else None)


def close(a, b, tol):
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("file")
    ap.add_argument("frames", type=int, help="expected number of frames (time steps)")
    ap.add_argument("particles", type=int, help="expected number of particles of the last frame")
    ap.add_argument("--times", type=floats, default=None, help="expected times, comma-separated")
    ap.add_argument("--counts", type=ints, default=None,
                    help="expected particles of every frame, comma-separated")
    ap.add_argument("--radius-min", type=float, default=None)
    ap.add_argument("--radius-max", type=float, default=None)
    ap.add_argument("--speed-max", type=float, default=None)
    ap.add_argument("--tol", type=float, default=1e-12)
    args = ap.parse_args()
    if args.times is not None and len(args.times) != args.frames:
        ap.error("--times lists %d times for %d frames" % (len(args.times), args.frames))
    if args.counts is not None and len(args.counts) != args.frames:
        ap.error("--counts lists %d counts for %d frames" % (len(args.counts), args.frames))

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
            times = [float(t) for t in raw_times]
    except Exception as e:  # ParaView raises many kinds; report them all the same way
        fail("%s: reading failed: %s" % (path, e), found)
    found["steps"] = len(times)
    found["times"] = times

    if len(times) != args.frames:
        fail("%s: %d time steps, expected %d" % (path, len(times), args.frames), found)
    if any(b <= a for a, b in zip(times, times[1:])):
        fail("%s: time steps do not increase: %s" % (path, times), found)
    if args.times is not None:
        for k, (got, want) in enumerate(zip(times, args.times)):
            if not close(got, want, args.tol):
                fail("%s: time step %d is %.17g, expected %.17g" % (path, k, got, want), found)

    counts = []
    data = None
    for k, t in enumerate(times):
        if args.counts is None and k + 1 < len(times):
            continue
        try:
            data, data_time = read_at(pvs, servermanager, reader, t)
        except Exception as e:
            fail("%s: reading time %s failed: %s" % (path, t, e), found)
        if data is None:
            fail("%s: the reader returned no dataset at time %s" % (path, t), found)
        if data_time is None or not close(data_time, t, 1e-12):
            fail("%s: read time %s, asked for %s" % (path, data_time, t), found)
        counts.append(data.GetNumberOfPoints())
    found["counts"] = counts
    if args.counts is not None and counts != args.counts:
        fail("%s: particles per frame %s, expected %s" % (path, counts, args.counts), found)
    if data is None:
        fail("%s: no time step to read" % path, found)

    n = data.GetNumberOfPoints()
    n_cells = data.GetNumberOfCells()
    cell_types = sorted({data.GetCellType(i) for i in range(n_cells)})
    found.update({"time": times[-1], "points": n, "cells": n_cells, "cell_types": cell_types})
    if n != args.particles:
        fail("%s: %d points at the last time, expected %d" % (path, n, args.particles), found)
    # VTK_VERTEX (1) or VTK_POLY_VERTEX (2): points without cells are not drawn.
    vertices = sum(data.GetCell(i).GetNumberOfPoints() for i in range(n_cells))
    if n > 0 and (not set(cell_types) <= {1, 2} or vertices != n):
        fail("%s: %d points but cells of types %s over %d vertices: the Polyvertex "
             "topology was not understood" % (path, n, cell_types, vertices), found)

    arrays = data.GetPointData()
    names = [arrays.GetArrayName(i) for i in range(arrays.GetNumberOfArrays())]
    found["point_arrays"] = names
    ranges = {}
    for name, components in (("velocity", 3), ("radius", 1)):
        array = arrays.GetArray(name)
        if array is None:
            fail("%s: no point array %r (found %s)" % (path, name, names), found)
        if array.GetNumberOfComponents() != components:
            fail("%s: array %r has %d components, expected %d"
                 % (path, name, array.GetNumberOfComponents(), components), found)
        if array.GetNumberOfTuples() != n:
            fail("%s: array %r has %d tuples for %d points"
                 % (path, name, array.GetNumberOfTuples(), n), found)
        # Component -1: the magnitude range for vectors.
        lo, hi = array.GetRange(-1 if components > 1 else 0)
        ranges[name] = [lo, hi]
        if n > 0 and not (math.isfinite(lo) and math.isfinite(hi)):
            fail("%s: %r has a non-finite range [%s, %s]" % (path, name, lo, hi), found)
    found["speed_range"] = ranges["velocity"]
    found["radius_range"] = ranges["radius"]
    ids = arrays.GetArray("id")
    if ids is None or ids.GetNumberOfTuples() != n:
        fail("%s: no point array 'id' of %d tuples" % (path, n), found)
    found["id_type"] = ids.GetDataTypeAsString()
    if ids.GetDataTypeSize() != 8 or ids.GetDataType() in (10, 11):  # VTK_FLOAT, VTK_DOUBLE
        fail("%s: ids read as %s, not as 64-bit integers" % (path, found["id_type"]), found)

    if n > 0:
        r_lo, r_hi = ranges["radius"]
        speed_hi = ranges["velocity"][1]
        if r_lo <= 0.0:
            fail("%s: a radius is %g <= 0" % (path, r_lo), found)
        if args.radius_min is not None and r_lo < args.radius_min and not close(r_lo, args.radius_min, args.tol):
            fail("%s: smallest radius %.17g below %.17g" % (path, r_lo, args.radius_min), found)
        if args.radius_max is not None and r_hi > args.radius_max and not close(r_hi, args.radius_max, args.tol):
            fail("%s: largest radius %.17g above %.17g" % (path, r_hi, args.radius_max), found)
        if args.speed_max is not None and speed_hi > args.speed_max and not close(speed_hi, args.speed_max, args.tol):
            fail("%s: largest speed %.17g above %.17g" % (path, speed_hi, args.speed_max), found)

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
            print("check_particles: unexpected error: %r" % (e,), file=sys.stderr)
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
