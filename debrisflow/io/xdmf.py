"""An XDMF 2 description of ``snapshots.h5`` so ParaView opens the particles
over time: :func:`write_xdmf` (checked with VTK's vtkXdmfReader, ParaView's
"XDMF Reader").

Layout of ``snapshots.xdmf`` (written beside the HDF5 file, which it names by
its relative file name, so the pair can be moved together)::

    Domain
      Grid "particles"  Collection / Temporal
        Grid "t=..."    Collection / Spatial, <Time Value=t (s)>   one per snapshot
          Grid "solid"  Uniform, Polyvertex topology               one per phase present
          Grid "fluid"  with N > 0 particles

Each phase grid has

* Geometry ``X_Y_Z`` (m): x and y are HyperSlabs (columns) of ``position``,
  z is the dataset ``elevation`` (terrain elevation under the particle, DTM
  runs); z = 0 without it, and y = 0 in 1D;
* one ``Scalar`` node attribute per 1-D dataset of the phase group (height,
  flow_depth, porosity, volume, smoothing_length, elevation, ...; named as
  the dataset, units as in ``docs/output_format.md``);
* one ``Vector`` node attribute per other N x k dataset, k <= 3 (velocity,
  surface_position, ...), padded to 3 components with zeros by
  ``Function="JOIN($0, $1, $2)"`` over the columns.

Zeros: XDMF has no constant array readable by every reader, so the zeros come
from the dataset ``/zeros`` (N_max x 1, float64, compressed: a few hundred
bytes) of a small side file ``<stem>.zeros.h5`` written beside the XDMF file;
grids read its first N rows through a HyperSlab. Both files are written to a
temporary name and renamed (``os.replace``).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import List, Optional, Tuple

import h5py
import numpy as np

from debrisflow.io import atomic
from debrisflow.io.results import _open
from debrisflow.records import PHASES

__all__ = ["write_xdmf", "xdmf_path", "ZEROS_DATASET"]

#: Dataset of zeros in the side file.
ZEROS_DATASET = "/zeros"
#: Datasets not written as attributes (position is the geometry).
GEOMETRY_FIELDS = ("position",)


def xdmf_path(snapshots_path: os.PathLike | str) -> Path:
    """``snapshots.h5`` -> ``snapshots.xdmf`` (same directory, same stem)."""
    return Path(snapshots_path).with_suffix(".xdmf")


def zeros_path(snapshots_path: os.PathLike | str) -> Path:
    """``snapshots.h5`` -> ``snapshots.zeros.h5``: the side file of zeros."""
    p = Path(snapshots_path)
    return p.with_name(p.stem + ".zeros.h5")


def _number(dtype: np.dtype) -> Tuple[str, str]:
    """XDMF (NumberType, Precision) of a numpy dtype."""
    kind = {"f": "Float", "i": "Int", "u": "UInt"}.get(dtype.kind)
    if kind is None:
        raise ValueError(f"no XDMF number type for dtype {dtype}")
    return kind, str(dtype.itemsize)


def _dims(shape) -> str:
    return " ".join(str(int(s)) for s in shape)


class _Builder:
    """Makes the DataItems of one XDMF file; records the largest N needing zeros."""

    def __init__(self, h5_name: str, zeros_name: str):
        self.h5_name, self.zeros_name = h5_name, zeros_name
        self.n_zeros = 0

    def hdf(self, parent, path: str, shape, dtype, file: Optional[str] = None) -> ET.Element:
        number, precision = _number(np.dtype(dtype))
        item = ET.SubElement(parent, "DataItem", Dimensions=_dims(shape), NumberType=number,
                             Precision=precision, Format="HDF")
        item.text = f"{file or self.h5_name}:{path}"
        return item

    def column(self, parent, path: str, shape, dtype, j: int) -> ET.Element:
        """Column j of an N x k dataset as an N x 1 HyperSlab."""
        n = int(shape[0])
        slab = ET.SubElement(parent, "DataItem", ItemType="HyperSlab", Dimensions=f"{n} 1", Type="HyperSlab")
        sel = ET.SubElement(slab, "DataItem", Dimensions="3 2", NumberType="Int", Format="XML")
        sel.text = f"0 {j} 1 1 {n} 1"  # start, stride, count (rows, columns)
        self.hdf(slab, path, shape, dtype)
        return slab

    def zeros(self, parent, n: int) -> ET.Element:
        """N x 1 zeros: the first N rows of the side file's /zeros."""
        self.n_zeros = max(self.n_zeros, n)
        slab = ET.SubElement(parent, "DataItem", ItemType="HyperSlab", Dimensions=f"{n} 1", Type="HyperSlab")
        sel = ET.SubElement(slab, "DataItem", Dimensions="3 2", NumberType="Int", Format="XML")
        sel.text = f"0 0 1 1 {n} 1"
        # the true extent is only known at the end: patched in write_xdmf
        item = self.hdf(slab, ZEROS_DATASET, (0, 1), np.float64, file=self.zeros_name)
        item.set("_zeros", "1")
        return slab


def _phase_grid(b: _Builder, parent, group: h5py.Group, path: str, name: str) -> bool:
    """One Uniform Polyvertex grid for a phase group; False if it has no particle."""
    pos = group.get("position")
    if not isinstance(pos, h5py.Dataset) or pos.shape[0] == 0:
        return False
    n = int(pos.shape[0])
    d = 1 if pos.ndim == 1 else int(pos.shape[1])
    grid = ET.SubElement(parent, "Grid", Name=name, GridType="Uniform")
    ET.SubElement(grid, "Topology", TopologyType="Polyvertex", NumberOfElements=str(n), NodesPerElement="1")
    geo = ET.SubElement(grid, "Geometry", GeometryType="X_Y_Z")
    if pos.ndim == 1:
        b.hdf(geo, f"{path}/position", pos.shape, pos.dtype)
    else:
        b.column(geo, f"{path}/position", pos.shape, pos.dtype, 0)
    if d >= 2:
        b.column(geo, f"{path}/position", pos.shape, pos.dtype, 1)
    else:
        b.zeros(geo, n)
    elev = group.get("elevation")
    if isinstance(elev, h5py.Dataset) and elev.shape == (n,):
        b.hdf(geo, f"{path}/elevation", elev.shape, elev.dtype)
    else:
        b.zeros(geo, n)
    for key, ds in group.items():
        if not isinstance(ds, h5py.Dataset) or key in GEOMETRY_FIELDS or ds.shape[:1] != (n,):
            continue
        if ds.dtype.kind not in "fiu" or ds.ndim > 2 or (ds.ndim == 2 and ds.shape[1] > 3):
            continue
        label = key
        if ds.ndim == 1:
            att = ET.SubElement(grid, "Attribute", Name=label, AttributeType="Scalar", Center="Node")
            b.hdf(att, f"{path}/{key}", ds.shape, ds.dtype)
            continue
        att = ET.SubElement(grid, "Attribute", Name=label, AttributeType="Vector", Center="Node")
        fn = ET.SubElement(att, "DataItem", ItemType="Function", Function="JOIN($0, $1, $2)", Dimensions=f"{n} 3")
        for j in range(3):
            if j < ds.shape[1]:
                b.column(fn, f"{path}/{key}", ds.shape, ds.dtype, j)
            else:
                b.zeros(fn, n)
    return True


def _snapshot_names(f: h5py.File) -> List[str]:
    """Complete snapshot groups (with a ``time``) in order, as the reader sees them."""
    snaps = f.get("snapshots")
    if snaps is None:
        return []
    return [n for n in sorted(snaps.keys()) if "time" in snaps[n].attrs]


def write_xdmf(snapshots_path: os.PathLike | str) -> Path:
    """Write ``<stem>.xdmf`` (and the side file ``<stem>.zeros.h5``) beside the
    snapshot file ``snapshots_path`` (e.g. ``results/snapshots.h5``) so
    ParaView shows every snapshot's particles at its time (s) with all
    per-particle fields; returns the XDMF path. Phases with no particle at a
    snapshot get no grid there. Raises FileNotFoundError without the file."""
    h5 = Path(snapshots_path)
    if not h5.is_file():
        raise FileNotFoundError(f"no snapshot file {h5}")
    out, zpath = xdmf_path(h5), zeros_path(h5)
    b = _Builder(h5.name, zpath.name)
    root = ET.Element("Xdmf", Version="2.0")
    domain = ET.SubElement(root, "Domain")
    with _open(h5) as f:  # the run it describes (debrisflow/io/run_dir.py)
        for key in ("run_id", "case_hash"):
            if key in f.attrs:
                value = f.attrs[key]
                ET.SubElement(domain, "Information", Name=key,
                              Value=value.decode() if isinstance(value, bytes) else str(value))
    series = ET.SubElement(domain, "Grid", Name="particles", GridType="Collection", CollectionType="Temporal")
    with _open(h5) as f:
        for name in _snapshot_names(f):
            group = f["snapshots"][name]
            t = float(group.attrs["time"])
            step = ET.SubElement(series, "Grid", Name=f"snapshot {name}", GridType="Collection",
                                 CollectionType="Spatial")
            ET.SubElement(step, "Time", Value=repr(t))
            for phase in (p for p in PHASES if p in group):
                _phase_grid(b, step, group[phase], f"/snapshots/{name}/{phase}", phase)
    for item in root.iter("DataItem"):
        if item.attrib.pop("_zeros", None):
            item.set("Dimensions", f"{b.n_zeros} 1")
    if b.n_zeros:
        with atomic.replacing(zpath) as tmp:
            with h5py.File(tmp, "w") as z:
                z.create_dataset(ZEROS_DATASET, shape=(b.n_zeros, 1), dtype=np.float64, fillvalue=0.0,
                                 chunks=(min(b.n_zeros, 65536), 1), compression="gzip", compression_opts=1)
                z[ZEROS_DATASET][...] = 0.0
                z.attrs["description"] = f"zeros for {out.name}: padding of 2-component vectors, z and y where absent"
    ET.indent(root, space=" ")
    head = '<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n'
    text = head + ET.tostring(root, encoding="unicode") + "\n"
    return atomic.write_text(out, text)
