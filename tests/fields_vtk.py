#!/usr/bin/env python3
"""Read a cohesive-FEM station with VTK's own reader and contour its pressure.

Usage: fields_vtk.py STATION.vtu CRACK.vtu ELEMENTS CRACK_EDGES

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
    station, crack, elements, edges = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    reader, grid = read(station)
    if grid.GetNumberOfCells() != elements:
        sys.exit(f"{station}: {grid.GetNumberOfCells()} cells, expected {elements}")
    if cell_types(grid) != {vtk.VTK_BIQUADRATIC_QUAD}:
        sys.exit(f"{station}: cell types {cell_types(grid)}, expected {{28}}")
    pd = grid.GetPointData()
    p = pd.GetArray("p_Pa")
    u = pd.GetArray("u_m")
    if p is None or u is None or u.GetNumberOfComponents() != 3:
        sys.exit(f"{station}: point arrays p_Pa and u_m (3 components) expected")
    pv = vtk_to_numpy(p)
    if any(math.isnan(v) for v in pv):
        sys.exit(f"{station}: p_Pa has NaN")
    lo, hi = float(pv.min()), float(pv.max())
    if not hi > lo:
        sys.exit(f"{station}: p_Pa is constant ({lo})")
    pd.SetActiveScalars("p_Pa")
    contour = vtk.vtkContourFilter()
    contour.SetInputConnection(reader.GetOutputPort())
    contour.SetInputArrayToProcess(0, 0, 0, vtk.vtkDataObject.FIELD_ASSOCIATION_POINTS, "p_Pa")
    contour.GenerateValues(5, lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo))
    contour.Update()
    out = contour.GetOutput()
    lines = out.GetNumberOfLines() if hasattr(out, "GetNumberOfLines") else 0
    if out.GetNumberOfCells() == 0 or lines == 0:
        sys.exit(f"{station}: vtkContourFilter on p_Pa gave {out.GetNumberOfCells()} cells, {lines} lines")
    _, cgrid = read(crack)
    if cgrid.GetNumberOfCells() != edges:
        sys.exit(f"{crack}: {cgrid.GetNumberOfCells()} cells, expected {edges}")
    if edges and cell_types(cgrid) != {vtk.VTK_QUADRATIC_EDGE}:
        sys.exit(f"{crack}: cell types {cell_types(cgrid)}, expected {{21}}")
    for name in ("opening_m", "p_Pa"):
        if cgrid.GetPointData().GetArray(name) is None:
            sys.exit(f"{crack}: no point array {name}")
    json.dump(
        {
            "vtk": vtk.vtkVersion.GetVTKVersion(),
            "cells": grid.GetNumberOfCells(),
            "points": grid.GetNumberOfPoints(),
            "p_range": [lo, hi],
            "contour_lines": lines,
            "contour_points": out.GetNumberOfPoints(),
            "crack_edges": cgrid.GetNumberOfCells(),
        },
        sys.stdout,
    )
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
