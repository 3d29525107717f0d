"""Intensity classes after a guideline (hazard.intensity): hand-picked cells
against the Swiss 1997 criteria, the scheme's validation, the class raster."""

import numpy as np
import pytest
from pydantic import ValidationError

from debrisflow.hazard.intensity import (DEFAULT_SCHEME, SCHEMES, SWISS_FLOOD_1997, IntensityClass, IntensityScheme,
                                         classify)

NAN = np.nan


def test_default_is_the_swiss_debris_flow_criteria():
    """BWW/BRP/BUWAL 1997, debris flow: high h > 1 m and v > 1 m/s, else medium
    wherever the flow reached; no low class."""
    assert DEFAULT_SCHEME.name == "swiss_debris_flow_1997"
    assert "1997" in DEFAULT_SCHEME.reference and "Hochwassergefahren" in DEFAULT_SCHEME.reference
    assert [c.name for c in DEFAULT_SCHEME.classes] == ["medium", "high"]
    high = DEFAULT_SCHEME.classes[1]
    assert (high.rule, high.depth_m, high.velocity_m_s) == ("all", 1.0, 1.0)
    assert SCHEMES["swiss_debris_flow_1997"] is DEFAULT_SCHEME


# (h m, v m/s) -> class: 0 none, 1 medium, 2 high (exact, integers)
DEBRIS_CELLS = [
    ((1.5, 2.0), 2),    # h > 1 and v > 1
    ((1.5, 0.5), 1),    # deep but slow
    ((0.5, 3.0), 1),    # fast but shallow
    ((0.05, 0.1), 1),   # any reached cell is at least medium
    ((1.0, 5.0), 1),    # h = 1 m exactly: not > 1 m
    ((3.0, 1.0), 1),    # v = 1 m/s exactly
    ((1.01, 1.01), 2),
    ((NAN, NAN), 0),    # never reached
    ((2.0, NAN), 1),    # reached, velocity unknown: criterion not met
]


def test_debris_flow_cells():
    h = np.array([c[0][0] for c in DEBRIS_CELLS])
    v = np.array([c[0][1] for c in DEBRIS_CELLS])
    got = classify(DEFAULT_SCHEME, h, v)
    assert got.dtype == np.uint8
    assert got.tolist() == [c[1] for c in DEBRIS_CELLS]


def test_flood_scheme_any_rule():
    """Swiss flood criteria (any): high h > 2 m or v h > 2 m^2/s, medium h > 0.5 m
    or v h > 0.5 m^2/s, low otherwise (reached)."""
    h = np.array([[0.3, 0.3, 0.7], [2.5, 0.4, NAN]])
    hv = np.array([[0.2, 0.7, 0.1], [0.1, 2.1, NAN]])
    got = classify(SWISS_FLOOD_1997, h, max_hv=hv)
    assert got.tolist() == [[1, 2, 2], [3, 3, 0]]


def test_pressure_threshold_in_kpa():
    s = IntensityScheme(name="p", reference="test", classes=[
        IntensityClass(name="reached", label="r", colour=(0, 0, 255)),
        IntensityClass(name="strong", label="s", colour=(255, 0, 0), pressure_kpa=30.0)])
    p_pa = np.array([29_999.0, 30_001.0, 100_000.0])
    assert classify(s, np.ones(3), max_pressure_pa=p_pa).tolist() == [1, 2, 2]


def test_missing_input_names_class_and_criterion():
    with pytest.raises(ValueError, match="'high'.*velocity_m_s.*max_velocity"):
        classify(DEFAULT_SCHEME, np.ones(3))
    with pytest.raises(ValueError, match="shape"):
        classify(DEFAULT_SCHEME, np.ones(3), np.ones(4))


@pytest.mark.parametrize("bad, match", [
    ({"colour": [0, 0, 300]}, "0..255"),
    ({"name": "High Class"}, "lower case"),
    ({"depth_m": -1.0}, "greater than or equal to 0"),
    ({"rule": "most"}, "'any' or 'all'"),
    ({"depth": 1.0}, "Extra inputs are not permitted"),
])
def test_class_validation(bad, match):
    good = {"name": "high", "label": "high", "colour": [255, 0, 0]}
    with pytest.raises(ValidationError, match=match):
        IntensityClass(**{**good, **bad})


def test_scheme_validation():
    c = {"name": "a", "label": "a", "colour": [1, 2, 3]}
    with pytest.raises(ValidationError, match="more than once"):
        IntensityScheme(name="s", reference="r", classes=[c, c])
    with pytest.raises(ValidationError, match="at least 1"):
        IntensityScheme(name="s", reference="r", classes=[])
    s = IntensityScheme.model_validate({"name": "s", "reference": "r", "classes": [
        c, {**c, "name": "b", "rule": "all", "depth_m": 2, "velocity_m_s": 3}]})
    assert s.classes[1].describe() == "h > 2 m and v > 3 m/s"
    assert s.needs() == {"depth_m", "velocity_m_s"}


def test_write_intensity(tmp_path):
    """The class raster: uint8 values as classified, a colour table, a .qml beside it."""
    import rasterio
    from affine import Affine

    from debrisflow.hazard.grid import GridSpec
    from debrisflow.hazard.intensity import write_intensity

    pytest.importorskip("debrisflow.io.styles")
    grid = GridSpec(Affine(10.0, 0, 500000.0, 0, -10.0, 5_000_000.0), "EPSG:32632", 2, 3)
    h = np.array([[1.5, 0.5, NAN], [2.0, 1.2, 0.1]])
    v = np.array([[2.0, 3.0, NAN], [0.5, 1.1, 0.1]])
    c = classify(DEFAULT_SCHEME, h, v)
    path = write_intensity(tmp_path / "intensity_class.tif", grid, c, tags={"members": 1})
    with rasterio.open(path) as src:
        assert src.dtypes[0] == "uint8"
        assert src.read(1).tolist() == [[2, 1, 0], [1, 2, 1]]
        assert src.colormap(1)[2][:3] == (220, 0, 0)
    assert path.with_suffix(".qml").is_file()


def test_a_runs_intensity_follows_its_case(tmp_path):
    """output.intensity of a DTM case: the flood scheme gives the class raster
    classify(swiss_flood_1997, max depth, max velocity, max h v) of the run's own
    rasters, cell for cell, with the scheme named in its tags; null writes none.
    (The Sham-Tseng-like case, 2 s, spacing 1 m.)"""
    from pathlib import Path

    import rasterio

    from debrisflow import api

    case = Path(__file__).resolve().parents[1] / "cases" / "terrain" / "sham_tseng_like.yaml"
    quick = ["numerics.particle_spacing=1.0", "time.end=2", "output.plots=false", "numerics.threads=1"]
    flood = api.run_case(api.load_case(case, quick + ["output.intensity=swiss_flood_1997"]), output=tmp_path / "a",
                         progress=False)
    assert flood.status == "complete"
    r = tmp_path / "a" / "rasters"

    def band(name):
        with rasterio.open(r / f"{name}.tif") as src:
            a = src.read(1, masked=True).astype(float)
            return a.filled(np.nan)

    want = classify(SWISS_FLOOD_1997, band("max_flow_depth"), band("max_velocity"), band("max_specific_discharge"))
    with rasterio.open(r / "intensity_class.tif") as src:
        got = src.read(1)
        assert "swiss_flood_1997" in " ".join(list(src.tags().values()) + [src.descriptions[0] or ""])
    assert np.array_equal(got, want) and set(np.unique(got)) >= {1, 2}
    none = api.run_case(api.load_case(case, quick + ["output.intensity=null"]), output=tmp_path / "b", progress=False)
    assert none.status == "complete" and not (tmp_path / "b" / "rasters" / "intensity_class.tif").exists()
    assert (tmp_path / "b" / "rasters" / "max_flow_depth.tif").exists()


def test_the_class_map_uses_the_schemes_colours_and_labels():
    """ensemble maps: intensity_class.png draws class k in the scheme's k-th
    colour (as the GeoTIFF's colour table) with one legend entry per class,
    highest first."""
    from matplotlib.figure import Figure

    from debrisflow.ensemble.maps import _draw_classes

    ax = Figure().add_subplot()
    v = np.array([[1.0, 2.0], [np.nan, 1.0]])
    _draw_classes(ax, v, (0, 2, 0, 2), DEFAULT_SCHEME)
    im = ax.get_images()[0]
    for k, c in enumerate(DEFAULT_SCHEME.classes, start=1):
        assert tuple(round(255 * x) for x in im.cmap(im.norm(k))[:3]) == tuple(c.colour)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == [c.label for c in DEFAULT_SCHEME.classes][::-1]
