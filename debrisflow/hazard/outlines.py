"""Masks on the grid as polygons in a GeoPackage (``outlines.gpkg``) for mappers.

One layer per mask (the inundated area, the deposit, each exceedance level,
...), named as given. **One feature per layer**: the True cells traced
cell edge by cell edge (``rasterio.features.shapes``, 4-connected, so cells
touching only at a corner are separate parts) and merged by
``shapely.union_all`` into one MultiPolygon, holes kept. Cells are squares
whose corners come from the transform, so the polygons' area is exactly
n_cells x dx^2 (m^2) for a grid of integer-metre coordinates (and to round-off
otherwise). A mapper who wants one feature per connected part uses QGIS
"Multipart to singleparts" (or ``shapely.get_parts``).

A feature's attributes: ``layer`` (its layer's name), ``area_m2`` (cells x
cell area, m^2), ``cells`` (the count), then the ``attributes`` common to all
layers (e.g. run id, units) and the layer's own ``layer_attributes`` (e.g. its
threshold). An empty mask gives an empty layer, still present (with its
fields), so a mapper sees it was computed and nothing was found; the
attributes are also stored as the layer's GeoPackage metadata (text), which
an empty layer keeps.

The file is written atomically: into a temporary file in the same folder, then
``os.replace``, so a reader never sees half a GeoPackage. SQLite neither
journals nor syncs that temporary file layer by layer (``OGR_SQLITE_*``,
:func:`_scratch_sqlite`); it is synced to disk once, before it replaces the
target. No layer has a spatial index: each holds one feature, so an R-tree
would index one box. (26 layers: 0.37 -> 0.06 s.)
"""

from __future__ import annotations

import contextlib
import math
import os
import uuid
import warnings as _warnings
from pathlib import Path
from typing import Mapping, Optional

import numpy as np

FILENAME = "outlines.gpkg"
RESERVED = ("layer", "area_m2", "cells")
_VALUE_TYPES = (bool, int, float, str, type(None), np.bool_, np.integer, np.floating)


def write_outlines(path, layers: Mapping[str, np.ndarray], transform, crs, attributes: Optional[Mapping] = None,
                   *, layer_attributes: Optional[Mapping[str, Mapping]] = None) -> Path:
    """Write the masks ``layers`` (name -> (ny, nx) bool mask on the grid of
    ``transform``) as polygon layers of the GeoPackage ``path`` (a folder:
    ``path/outlines.gpkg``); return its path. ``crs``: the grid's (a rasterio
    CRS, WKT, "EPSG:32632"; None writes none). ``attributes``: name -> value
    (str, int, float, bool or None) for every feature; ``layer_attributes``:
    layer name -> such a mapping for that layer only. Raises ValueError naming
    the layer or attribute for a bad name, mask or value."""
    path = Path(path)
    if path.is_dir():
        path = path / FILENAME
    if path.suffix.lower() != ".gpkg":
        raise ValueError(f"{path}: a GeoPackage file name ending in .gpkg (or a folder) is required")
    common = _attributes(attributes, "attributes")
    own = dict(layer_attributes or {})
    _check_layers(layers, own)
    wkt = _wkt(crs)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp.gpkg")
    try:
        with _scratch_sqlite():
            _write_layers(tmp, layers, transform, wkt, common, own)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _write_layers(tmp: Path, layers, transform, wkt, common: dict, own: dict) -> None:
    import pyogrio.raw

    for name, mask in layers.items():
        extra = {**common, **_attributes(own.get(name), f"layer_attributes[{name!r}]")}
        geom, cells = polygons(np.asarray(mask), transform)
        area = cells * abs(transform.a * transform.e - transform.b * transform.d)
        values = {"layer": name, "area_m2": float(area), "cells": int(cells), **extra}
        n = 0 if geom is None else 1
        fields = list(values)
        data = [_column(values[k], n) for k in fields]
        wkb = np.array([] if geom is None else [_wkb(geom)], dtype=object)
        with _warnings.catch_warnings():
            _warnings.filterwarnings("ignore", "'crs' was not provided")
            pyogrio.raw.write(tmp, wkb, data, fields, layer=name, driver="GPKG", geometry_type="MultiPolygon",
                              crs=wkt, layer_options={"SPATIAL_INDEX": "NO"},
                              layer_metadata={k: "" if v is None else str(v) for k, v in values.items() if k != "layer"})


@contextlib.contextmanager
def _scratch_sqlite():
    """Within: GDAL's SQLite keeps its journal in memory and does not sync
    each commit (one commit per layer) to disk; restored on exit. Only for a
    temporary file that is synced once when complete."""
    import pyogrio

    options = {"OGR_SQLITE_SYNCHRONOUS": "OFF", "OGR_SQLITE_JOURNAL": "MEMORY"}
    before = {k: pyogrio.get_gdal_config_option(k) for k in options}
    pyogrio.set_gdal_config_options(options)
    try:
        yield
    finally:
        pyogrio.set_gdal_config_options(before)


def polygons(mask: np.ndarray, transform):
    """(MultiPolygon of the True cells in map coordinates, or None when there
    are none; the number of True cells)."""
    import shapely
    from rasterio.features import shapes

    cells = int(np.count_nonzero(mask))
    if cells == 0:
        return None, 0
    parts = [shapely.geometry.shape(g) for g, _ in
             shapes(mask.astype(np.uint8), mask=mask, connectivity=4, transform=transform)]
    merged = shapely.union_all(parts)
    if merged.geom_type == "Polygon":
        merged = shapely.MultiPolygon([merged])
    return merged, cells


def _wkb(geom) -> bytes:
    import shapely

    return shapely.to_wkb(geom)


def _wkt(crs) -> Optional[str]:
    from rasterio.crs import CRS

    if crs is None or crs == "":
        return None
    return (crs if isinstance(crs, CRS) else CRS.from_user_input(crs)).to_wkt()


def _check_layers(layers, own) -> None:
    if not isinstance(layers, Mapping) or not layers:
        raise ValueError("layers: a mapping of at least one layer name -> boolean mask is required")
    seen, shape = {}, None
    for name, mask in layers.items():
        if not isinstance(name, str) or not name.strip() or name.lower().startswith(("gpkg_", "rtree_")):
            raise ValueError(f"layers: name {name!r}; a non-empty text not starting with gpkg_ or rtree_ "
                             "(reserved by GeoPackage) is required")
        low = name.lower()
        if low in seen:  # GeoPackage table names are case-insensitive (SQLite)
            raise ValueError(f"layers: names {seen[low]!r} and {name!r} differ only in case; GeoPackage layer "
                             "names must differ in more than case")
        seen[low] = name
        m = np.asarray(mask)
        if m.dtype != np.bool_ or m.ndim != 2:
            raise ValueError(f"layers[{name!r}]: a 2-D boolean mask is required, got dtype {m.dtype}, shape "
                             f"{m.shape}")
        if shape is not None and m.shape != shape:
            raise ValueError(f"layers[{name!r}]: shape {m.shape} differs from the other layers' {shape}; all "
                             "masks must be on one grid")
        shape = m.shape
    unknown = [k for k in own if k not in layers]
    if unknown:
        raise ValueError(f"layer_attributes: {unknown[0]!r} is not a layer; the layers: {', '.join(layers)}")


def _attributes(attrs, where: str) -> dict:
    out = {}
    for k, v in dict(attrs or {}).items():
        if not isinstance(k, str) or not k or k.lower() in RESERVED:
            raise ValueError(f"{where}: attribute name {k!r}; a non-empty text other than "
                             f"{', '.join(RESERVED)} (written by write_outlines) is required")
        if not isinstance(v, _VALUE_TYPES) or (isinstance(v, (float, np.floating)) and not math.isfinite(v)):
            raise ValueError(f"{where}: attribute {k!r} = {v!r}; a text, integer, finite number, true/false or "
                             "None is required")
        out[k] = v.item() if isinstance(v, np.generic) else v
    return out


def _column(value, n: int) -> np.ndarray:
    """One attribute as a column of n (0 or 1) values, typed by the value."""
    if isinstance(value, bool):
        dtype = np.bool_
    elif isinstance(value, int):
        dtype = np.int64
    elif isinstance(value, float):
        dtype = np.float64
    else:  # str or None
        dtype = object
    return np.array([value] * n, dtype=dtype)
