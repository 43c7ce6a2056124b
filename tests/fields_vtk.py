#!/usr/bin/env python3
"""Read a cohesive-FEM station with VTK's own reader and contour its pressure.

Usage: fields_vtk.py [--triangles [--scalar NAME]] STATION.vtu CRACK.vtu ELEMENTS CRACK_EDGES

With --triangles (a crack-path station) the cells are VTK_QUADRATIC_TRIANGLE
(22), the contoured array is sigma1_Pa (or NAME: p_Pa for a saturated
station) and the crack block needs only opening_m; otherwise:

Checks (exit status 1 with a message on failure), then prints one JSON line:
  * STATION.vtu: ELEMENTS cells, all VTK_BIQUADRATIC_QUAD (28), the point
    arrays p_Pa (no NaN) and u_m (3 components);
  * vtkContourFilter on p_Pa at 5 values inside its range gives a non-empty
    set of lines (polyline cells);
  * CRACK.vtu: CRACK_EDGES cells, all VTK_QUADRATIC_EDGE (21), with the
    point arrays opening_m and p_Pa.
"""
import json
import math
import sys

import vtk
from vtk.util.numpy_support import vtk_to_numpy


def read(path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    grid = r.GetOutput()
    if grid is None or grid.GetNumberOfPoints() == 0:
        sys.exit(f"{path}: VTK read no points")
    return r, grid


def cell_types(grid):
    return {grid.GetCellType(i) for i in range(grid.GetNumberOfCells())}


def main():
    args = sys.argv[1:]
    triangles = args[:1] == ["--triangles"]
    if triangles:
        args = args[1:]
    scalar = None
    if args[:1] == ["--scalar"]:
        scalar, args = args[1], args[2:]
    station, crack, elements, edges = args[0], args[1], int(args[2]), int(args[3])
    cell, default = (vtk.VTK_QUADRATIC_TRIANGLE, "sigma1_Pa") if triangles else (vtk.VTK_BIQUADRATIC_QUAD, "p_Pa")
    scalar = scalar or default
    crack_arrays = ("opening_m",) if triangles else ("opening_m", "p_Pa")
    reader, grid = read(station)
    if grid.GetNumberOfCells() != elements:
        sys.exit(f"{station}: {grid.GetNumberOfCells()} cells, expected {elements}")
    if cell_types(grid) != {cell}:
        sys.exit(f"{station}: cell types {cell_types(grid)}, expected {{{cell}}}")
    pd = grid.GetPointData()
    p = pd.GetArray(scalar)
    u = pd.GetArray("u_m")
    if p is None or u is None or u.GetNumberOfComponents() != 3:
        sys.exit(f"{station}: point arrays {scalar} and u_m (3 components) expected")
    pv = vtk_to_numpy(p)
    if any(math.isnan(v) for v in pv):
        sys.exit(f"{station}: {scalar} has NaN")
    lo, hi = float(pv.min()), float(pv.max())
    if not hi > lo:
        sys.exit(f"{station}: {scalar} is constant ({lo})")
    pd.SetActiveScalars(scalar)
    contour = vtk.vtkContourFilter()
    contour.SetInputConnection(reader.GetOutputPort())
    contour.SetInputArrayToProcess(0, 0, 0, vtk.vtkDataObject.FIELD_ASSOCIATION_POINTS, scalar)
    contour.GenerateValues(5, lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo))
    contour.Update()
    out = contour.GetOutput()
    lines = out.GetNumberOfLines() if hasattr(out, "GetNumberOfLines") else 0
    if out.GetNumberOfCells() == 0 or lines == 0:
        sys.exit(f"{station}: vtkContourFilter on {scalar} gave {out.GetNumberOfCells()} cells, {lines} lines")
    _, cgrid = read(crack)
    if cgrid.GetNumberOfCells() != edges:
        sys.exit(f"{crack}: {cgrid.GetNumberOfCells()} cells, expected {edges}")
    if edges and cell_types(cgrid) != {vtk.VTK_QUADRATIC_EDGE}:
        sys.exit(f"{crack}: cell types {cell_types(cgrid)}, expected {{21}}")
    for name in crack_arrays:
        if cgrid.GetPointData().GetArray(name) is None:
            sys.exit(f"{crack}: no point array {name}")
    json.dump(
        {
            "vtk": vtk.vtkVersion.GetVTKVersion(),
            "cells": grid.GetNumberOfCells(),
            "points": grid.GetNumberOfPoints(),
            "range": [lo, hi],
            "contour_lines": lines,
            "contour_points": out.GetNumberOfPoints(),
            "crack_edges": cgrid.GetNumberOfCells(),
        },
        sys.stdout,
    )
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
