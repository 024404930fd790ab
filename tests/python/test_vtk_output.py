"""The impact bench's VTK snapshots, read by VTK itself (the library ParaView is built on)."""

import json
import pathlib
import subprocess

import numpy as np
import pytest
import vtk
from vtk.util.numpy_support import vtk_to_numpy

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "conecrusher"


@pytest.fixture(scope="module")
def snapshots(tmp_path_factory):
    out = tmp_path_factory.mktemp("impact")
    run = subprocess.run(
        [str(BIN), "bench", "impact", "--cells", "40", "--speed", "25", "--out", str(out), "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    summary = json.loads(run.stdout)
    return summary, [out / "impact_0000.vtu", out / "impact_0001.vtu"]


def read(path):
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(path))
    reader.Update()
    assert reader.GetErrorCode() == 0
    return reader.GetOutput()


def closed_volume(cell):
    """Volume of a VTK polyhedron by the divergence theorem over the faces VTK parsed, after
    checking that they close: every edge is used twice, in opposite directions."""
    edges = {}
    volume = 0.0
    for f in range(cell.GetNumberOfFaces()):
        face = cell.GetFace(f)
        ids = [face.GetPointId(k) for k in range(face.GetNumberOfPoints())]
        p = vtk_to_numpy(face.GetPoints().GetData())
        for k in range(1, len(p) - 1):
            volume += np.dot(p[0], np.cross(p[k], p[k + 1])) / 6.0
        for a, b in zip(ids, ids[1:] + ids[:1]):
            edges[(a, b)] = edges.get((a, b), 0) + 1
    for (a, b), n in edges.items():
        assert n == 1 and edges.get((b, a)) == 1, "open or inconsistently oriented surface"
    return volume


def test_every_cell_is_a_closed_polyhedron_with_the_rock_volume(snapshots):
    summary, paths = snapshots
    for path in paths:
        grid = read(path)
        assert grid.GetNumberOfCells() == summary["cells"]
        ours = vtk_to_numpy(grid.GetCellData().GetArray("cell_volume"))
        total = 0.0
        for c in range(grid.GetNumberOfCells()):
            assert grid.GetCellType(c) == vtk.VTK_POLYHEDRON
            cell = grid.GetCell(c)
            assert cell.GetNumberOfFaces() >= 4
            v = closed_volume(cell)
            assert v == pytest.approx(ours[c], rel=1e-7)
            total += v
        # The cells add up to the rock, before and after impact (cells are rigid: fracture
        # moves them, it never changes them).
        assert total == pytest.approx(summary["volume_m3"], rel=1e-7)


def test_cell_data_carries_velocity_fragments_and_damage(snapshots):
    summary, paths = snapshots
    before, after = read(paths[0]), read(paths[1])
    for grid in (before, after):
        data = grid.GetCellData()
        assert data.GetArray("velocity").GetNumberOfComponents() == 3
        assert data.GetArray("fragment_id") is not None
        damage = vtk_to_numpy(data.GetArray("damage"))
        assert ((damage >= 0.0) & (damage <= 1.0)).all()
    v0 = vtk_to_numpy(before.GetCellData().GetArray("velocity"))
    assert v0[:, 2] == pytest.approx(-25.0)
    fragments = vtk_to_numpy(after.GetCellData().GetArray("fragment_id"))
    assert len(set(fragments.tolist())) == summary["fragments"]
