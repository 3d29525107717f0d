"""snapshots.xdmf: every DataItem resolves, against the HDF5 files, to the
arrays it declares; the grids, times and padded vectors are the snapshot's.

The XML is evaluated here by a small independent interpreter of the XDMF
subset write_xdmf uses (HDF, XML, HyperSlab, Function JOIN). If VTK's XDMF
reader (vtkXdmfReader, ParaView's "XDMF Reader") or meshio is importable it
reads the file too; those parts are skipped otherwise.
"""

import importlib.util
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from debrisflow.io import SnapshotWriter
from debrisflow.io.xdmf import write_xdmf
from debrisflow.records import RunStats, Snapshot

TIMES = [0.0, 0.5, 1.25]


def fields(n, d, t, elevation):
    rng = np.random.default_rng(int(10 * t) + n)
    f = {"position": rng.random((n, d)) * 100, "velocity": rng.random((n, d)) - 0.5,
         "height": rng.random(n), "flow_depth": rng.random(n), "porosity": rng.random(n),
         "volume": rng.random(n), "smoothing_length": rng.random(n)}
    if elevation:
        f["elevation"] = 500.0 + rng.random(n)
    return f


def write_run(out, d, elevation, counts=((3, 2), (4, 0), (0, 5))):
    """Snapshots at TIMES with (solid, fluid) particle counts; 0: phase absent."""
    with SnapshotWriter(out / "snapshots.h5", {"dimension": d}) as w:
        for t, (ns, nf) in zip(TIMES, counts):
            phases = {p: fields(n, d, t, elevation) for p, n in (("solid", ns), ("fluid", nf)) if n}
            w.write_snapshot(Snapshot(t, phases))
        w.finish(RunStats(status="complete"))
    return out / "snapshots.h5"


def dims(item):
    return tuple(int(v) for v in item.get("Dimensions").split())


def evaluate(item, base):
    """The array a DataItem stands for; asserts it has the declared Dimensions
    and that every HDF reference exists with the declared shape."""
    kind = item.get("ItemType", "Uniform")
    if kind == "HyperSlab":
        sel_item, src_item = list(item)
        sel = evaluate(sel_item, base).astype(int)
        src = evaluate(src_item, base)
        start, stride, count = sel
        assert np.all(start + stride * (count - 1) < src.shape), "hyperslab outside its dataset"
        out = src[tuple(slice(a, a + s * c, s) for a, s, c in zip(start, stride, count))]
    elif kind == "Function":
        assert item.get("Function") == "JOIN($0, $1, $2)"
        out = np.hstack([evaluate(child, base).reshape(-1, 1) for child in item])
    elif item.get("Format") == "XML":
        out = np.array(item.text.split(), dtype=float).reshape(dims(item))
    else:
        assert item.get("Format") == "HDF"
        fname, path = item.text.strip().split(":")
        assert "/" not in fname, "the HDF5 file must be named relative to the XDMF file"
        with h5py.File(base / fname, "r") as f:
            assert path in f, f"{fname}:{path} does not exist"
            ds = f[path]
            assert ds.shape == dims(item), f"{path}: declared {dims(item)}, stored {ds.shape}"
            assert (item.get("NumberType"), item.get("Precision")) == ("Float", str(ds.dtype.itemsize))
            out = ds[()]
    assert out.shape == dims(item), f"{kind} item: declared {dims(item)}, evaluates to {out.shape}"
    return out


@pytest.mark.parametrize("d,elevation", [(2, True), (2, False), (1, False)])
def test_xdmf_describes_every_snapshot_and_field(tmp_path, d, elevation):
    h5 = write_run(tmp_path, d, elevation)
    path = write_xdmf(h5)
    assert path == tmp_path / "snapshots.xdmf"
    assert not list(tmp_path.glob(".*.tmp"))
    root = ET.parse(path).getroot()
    assert root.tag == "Xdmf"
    (series,) = root.find("Domain")
    assert (series.get("GridType"), series.get("CollectionType")) == ("Collection", "Temporal")
    steps = list(series)
    assert [float(s.find("Time").get("Value")) for s in steps] == TIMES
    names = [[g.get("Name") for g in s.findall("Grid")] for s in steps]
    assert names == [["solid", "fluid"], ["solid"], ["fluid"]]  # absent phases have no grid
    n_grids = 0
    with h5py.File(h5) as f:
        for k, step in enumerate(steps):
            assert step.get("CollectionType") == "Spatial"
            for grid in step.findall("Grid"):
                n_grids += 1
                data = {key: ds[()] for key, ds in f[f"snapshots/{k:06d}/{grid.get('Name')}"].items()}
                n = data["volume"].size
                topo = grid.find("Topology")
                assert (topo.get("TopologyType"), topo.get("NumberOfElements")) == ("Polyvertex", str(n))
                geo = grid.find("Geometry")
                assert geo.get("GeometryType") == "X_Y_Z"
                xyz = np.hstack([evaluate(i, tmp_path).reshape(n, 1) for i in geo])
                pos = data["position"].reshape(n, d)
                z = data["elevation"] if elevation else np.zeros(n)
                y = pos[:, 1] if d == 2 else np.zeros(n)
                np.testing.assert_array_equal(xyz, np.column_stack([pos[:, 0], y, z]))
                attrs = {a.get("Name"): a for a in grid.findall("Attribute")}
                scalars = {k for k, v in data.items() if v.ndim == 1}
                assert set(attrs) == scalars | {"velocity"}
                for key in scalars:
                    assert attrs[key].get("AttributeType") == "Scalar"
                    np.testing.assert_array_equal(evaluate(attrs[key][0], tmp_path), data[key])
                vel = attrs["velocity"]
                assert (vel.get("AttributeType"), vel.get("Center")) == ("Vector", "Node")
                expected = np.zeros((n, 3))
                expected[:, :d] = data["velocity"].reshape(n, d)
                np.testing.assert_array_equal(evaluate(vel[0], tmp_path), expected)
    assert n_grids == 4


def test_xdmf_is_rewritten_and_refuses_a_missing_file(tmp_path):
    h5 = write_run(tmp_path, 2, True)
    write_xdmf(h5)
    write_run(tmp_path, 2, True, counts=((7, 0), (7, 0), (7, 0)))
    root = ET.parse(write_xdmf(h5)).getroot()
    assert [g.get("NumberOfElements") for g in root.iter("Topology")] == ["7", "7", "7"]
    with pytest.raises(FileNotFoundError):
        write_xdmf(tmp_path / "nothing.h5")


@pytest.mark.skipif(importlib.util.find_spec("vtkmodules") is None, reason="VTK not installed")
def test_vtk_xdmf_reader_reads_the_particles(tmp_path):
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as sddp
    from vtkmodules.vtkIOXdmf2 import vtkXdmfReader

    h5 = write_run(tmp_path, 2, True)
    reader = vtkXdmfReader()
    reader.SetFileName(str(write_xdmf(h5)))
    reader.UpdateInformation()
    assert list(reader.GetOutputInformation(0).Get(sddp.TIME_STEPS())) == TIMES
    reader.UpdateTimeStep(TIMES[0])
    blocks = reader.GetOutputDataObject(0)
    assert blocks.GetNumberOfBlocks() == 2
    solid = blocks.GetBlock(0)
    with h5py.File(h5) as f:
        g = f["snapshots/000000/solid"]
        xyz = np.column_stack([g["position"][()], g["elevation"][()]])
        vel = np.column_stack([g["velocity"][()], np.zeros(3)])
    np.testing.assert_allclose(vtk_to_numpy(solid.GetPoints().GetData()), xyz)
    np.testing.assert_allclose(vtk_to_numpy(solid.GetPointData().GetArray("velocity")), vel)


@pytest.mark.skipif(importlib.util.find_spec("meshio") is None, reason="meshio not installed")
def test_meshio_resolves_the_hdf_references(tmp_path):
    """meshio reads no collections, hyperslabs or functions; its DataItem
    reader still checks that each plain HDF reference resolves, relative to
    the XDMF file, to the stored dataset."""
    from meshio.xdmf.main import XdmfReader

    h5 = write_run(tmp_path, 2, True)
    path = write_xdmf(h5)
    reader = XdmfReader(str(path))
    items = [i for i in ET.parse(path).getroot().iter("DataItem") if i.get("Format") == "HDF"]
    assert len(items) > 20
    with h5py.File(h5) as f:
        for item in items:
            fname, ds = item.text.strip().split(":")
            if fname == h5.name:
                np.testing.assert_array_equal(reader._read_data_item(item), f[ds][()])
