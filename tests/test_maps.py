"""Maps of a DTM run: hillshade and contour interval against exact values,
which cells are coloured, and the PNGs draw_maps / draw_plots write (on the
synthetic run of test_terrain_report)."""

import math

import numpy as np
import pytest
from test_terrain_report import THR, dtm_run

from debrisflow.postprocess.maps import MAPS, _crop, _view, contour_interval, draw_maps, hillshade, visible
from debrisflow.postprocess.plots import draw_plots
from debrisflow.postprocess.terrain_report import load_rasters

PNG = b"\x89PNG\r\n\x1a\n"


def test_hillshade_of_planes():
    """Sun in the NW at 45 deg: a flat cell gets sin 45; a 45 deg slope facing
    NW (z rising to the SE) faces the sun (1); facing SE it is in shadow (0)."""
    dx = 2.0
    x, y = np.meshgrid(np.arange(6) * dx, -np.arange(5) * dx)  # rows run southwards
    assert np.allclose(hillshade(np.zeros_like(x), dx), math.sqrt(0.5))
    towards_se = (x - y) / math.sqrt(2.0)  # |grad z| = 1
    assert np.allclose(hillshade(towards_se, dx), 1.0)
    assert np.allclose(hillshade(-towards_se, dx), 0.0)
    z = towards_se.copy()
    z[2, 3] = np.nan
    shade = hillshade(z, dx)
    assert np.isnan(shade[2, 3]) and np.isfinite(shade).sum() == z.size - 1


@pytest.mark.parametrize("relief,step", [(150.0, 20.0), (37.0, 5.0), (1000.0, 100.0), (24.0, 2.5), (0.0, 1.0)])
def test_contour_interval(relief, step):
    assert contour_interval(relief) == step


def test_coloured_cells(tmp_path):
    dtm_run(tmp_path)
    r = load_rasters(tmp_path)
    depth = visible(r, "max_flow_depth", THR)
    assert depth.sum() == 61 * 5  # the corridor; the 0.005 m cell is below the threshold
    arrival = visible(r, "arrival_time", THR)
    assert np.array_equal(arrival, depth)  # includes t = 0 in the release area
    assert visible(r, "deposit_thickness", THR).sum() == 15  # not the 0.004 m film
    x0, x1, y0, y1 = _view(r, THR)
    assert x0 < 20 and x1 > 330 and y0 < 40 and y1 > 60  # the flow, with a margin
    assert (x0, y0) >= (-2.5, -2.5) and (x1, y1) <= (402.5, 102.5)  # inside the raster
    cut = _crop(r, (100.0, 200.0, 40.0, 60.0))
    assert cut["max_flow_depth"].values.shape == (7, 23)  # y 35..65, x 95..205 (one cell around)
    xc, yc = cut["elevation"].centres()
    assert (xc[0], xc[-1], yc[0], yc[-1]) == (95.0, 205.0, 65.0, 35.0)
    y = np.full(23, 50.0)
    np.testing.assert_array_equal(cut["elevation"].sample(xc, y), r["elevation"].sample(xc, y))


def test_draw_maps_and_the_draw_plots_hook(tmp_path):
    res = dtm_run(tmp_path)
    (tmp_path / "rasters" / "max_pressure.tif").unlink()
    out = tmp_path / "maps"
    paths = draw_maps(tmp_path, out, threshold=THR)
    expected = {f"map_{n}.png" for n in MAPS if n != "max_pressure"} | {"front_travel.png"}
    assert {p.name for p in paths} == expected
    for p in paths:
        assert p.parent == out and p.read_bytes()[:8] == PNG and p.stat().st_size > 5000
    assert not list(out.glob(".*"))
    names = {p.name for p in draw_plots(res, tmp_path)}
    assert names == {"depth_map.png", "front.png"} | expected


def test_no_rasters_no_maps(tmp_path):
    res = dtm_run(tmp_path, rasters=False)
    assert {p.name for p in draw_plots(res, tmp_path)} == {"depth_map.png", "front.png"}
    with pytest.raises(ValueError, match="elevation.tif"):
        draw_maps(tmp_path, tmp_path)
