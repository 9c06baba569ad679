"""Reads every file of a `polymorph run` folder with VTK itself and checks it against
summary.csv: array names and sizes, the .pvd time values, cell and vertex counts, and the
species totals and extrema. Usage: python check_run.py DIR [DIR ...]; exit 1 on a mismatch."""

import csv
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL:", msg)


def close(a, b, rel=1e-12):
    return abs(a - b) <= rel * max(1.0, abs(a), abs(b))


def pvd_entries(path):
    root = ET.parse(path).getroot()
    if root.get("type") != "Collection":
        fail(f"{path}: not a VTK collection")
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def read(reader_class, path):
    r = reader_class()
    r.SetFileName(str(path))
    r.Update()
    if r.GetErrorCode() != 0:
        fail(f"{path}: VTK could not read it (error {r.GetErrorCode()})")
    return r.GetOutput()


def check(run):
    run = Path(run)
    rows = list(csv.DictReader(open(run / "summary.csv")))
    times = [float(r["t"]) for r in rows]
    species = [k[: -len("_total")] for k in rows[0] if k.endswith("_total")]
    print(f"{run}: {len(rows)} frames, species {species}")
    if (run / "cells.pvd").exists():
        entries = pvd_entries(run / "cells.pvd")
        if len(entries) != len(rows):
            fail(f"cells.pvd has {len(entries)} frames, summary.csv {len(rows)}")
        for (t, name), row in zip(entries, rows):
            if not close(t, float(row["t"]), 1e-9):
                fail(f"cells.pvd time {t} vs summary {row['t']}")
            poly = read(vtk.vtkXMLPolyDataReader, run / name)
            cells, verts = poly.GetNumberOfCells(), poly.GetNumberOfPoints()
            if cells != int(row["cells"]) or verts != int(row["vertices"]):
                fail(f"{name}: {cells} cells, {verts} points; summary {row['cells']}, {row['vertices']}")
            cd = poly.GetCellData()
            names = [cd.GetArrayName(i) for i in range(cd.GetNumberOfArrays())]
            for need in ["area", "perimeter", "type", "neighbours"]:
                if need not in names:
                    fail(f"{name}: no cell array {need} (has {names})")
            for i in range(cd.GetNumberOfArrays()):
                if cd.GetArray(i).GetNumberOfTuples() != cells:
                    fail(f"{name}: array {names[i]} has {cd.GetArray(i).GetNumberOfTuples()} tuples")
            if cells:
                area = vtk_to_numpy(cd.GetArray("area"))
                if (area <= 0).any():
                    fail(f"{name}: a non-positive cell area")
                types = vtk_to_numpy(cd.GetArray("type"))
                per_type = [k for k in rows[0] if k.startswith("cells_")]
                for index, column in enumerate(per_type):
                    if (types == index).sum() != int(row[column]):
                        fail(f"{name}: {(types == index).sum()} cells of type {column[6:]}, summary {row[column]}")
            vel = poly.GetPointData().GetArray("velocity")
            if vel is None or vel.GetNumberOfTuples() != verts or vel.GetNumberOfComponents() != 3:
                fail(f"{name}: no 3-component point array velocity per vertex")
    if (run / "grid.pvd").exists():
        entries = pvd_entries(run / "grid.pvd")
        if len(entries) != len(rows):
            fail(f"grid.pvd has {len(entries)} frames, summary.csv {len(rows)}")
        for (t, name), row in zip(entries, rows):
            if not close(t, float(row["t"]), 1e-9):
                fail(f"grid.pvd time {t} vs summary {row['t']}")
            grid = read(vtk.vtkXMLStructuredGridReader, run / name)
            dims = [0, 0, 0]
            grid.GetDimensions(dims)
            nx, ny = dims[0], dims[1]
            pts = vtk_to_numpy(grid.GetPoints().GetData())
            dx = pts[1, 0] - pts[0, 0]
            dy = pts[nx, 1] - pts[0, 1]
            pd = grid.GetPointData()
            for s in species:
                arr = pd.GetArray(s)
                if arr is None:
                    continue
                if arr.GetNumberOfTuples() != nx * ny:
                    fail(f"{name}: {s} has {arr.GetNumberOfTuples()} values for {nx} x {ny} nodes")
                c = vtk_to_numpy(arr)
                # Each node's own area: half on an edge, a quarter at a corner.
                wx = np.full(nx, dx)
                wx[[0, -1]] *= 0.5
                wy = np.full(ny, dy)
                wy[[0, -1]] *= 0.5
                total = float((c.reshape(ny, nx) * np.outer(wy, wx)).sum())
                if not close(total, float(row[f"{s}_total"]), 1e-9):
                    fail(f"{name}: {s} total {total} vs summary {row[s + '_total']}")
                if c.min() != float(row[f"{s}_min"]) or c.max() != float(row[f"{s}_max"]):
                    fail(f"{name}: {s} extrema {c.min()} {c.max()} vs summary")
    elif species:
        fail(f"{run}: species in summary.csv but no grid.pvd")


for d in sys.argv[1:]:
    check(d)
if failures:
    print(f"{len(failures)} failure(s)")
    sys.exit(1)
print("all VTK checks passed")
