"""Large DTMs are read in windows that grow with the flow (terrain.TerrainWindow).

A 30 deg plane of 3,000 x 200 cells of 0.5 m (600,000 cells) is read whole
and, with ``bed.full_read_cells`` below its size, in windows around the mass
(``window_margin`` 20 m). Checked: the windowed run reads a small part of the
raster at the start, grows its window as the block slides, and gives the same
particles as the whole-raster run (the flow-scale bed on the window equals
the full raster's: TerrainWindow reads ``pad`` cells beyond it).
"""

from __future__ import annotations

import numpy as np
import pytest

from debrisflow.config.schema import Case
from debrisflow.run_loop import run
from debrisflow.setup import lower
from debrisflow.terrain import generated, inclined_plane, write_geotiff
from debrisflow.verification.runner import MemoryRun, _Keep
from debrisflow.records import RunStats


def _case(full_read_cells):
    return Case.model_validate(dict(
        dimension=2,
        bed=dict(type="dtm", file="big.tif", window_margin=20.0, full_read_cells=full_read_cells),
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=20.0),
                               basal_normal_stress="total")),
        initial=[dict(region=dict(shape="rectangle", x_min=20.0, x_max=30.0, y_min=-5.0, y_max=5.0), h_s=1.0, h_w=0.0)],
        numerics=dict(particle_spacing=1.0, threads=1),
        time=dict(end=6.0, snapshot_interval=2.0),
        output=dict(rasters=True),
    ))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("window")
    write_geotiff(d / "big.tif", generated(inclined_plane(30.0), (0.0, 1499.5), (-50.0, 49.5), 0.5))
    out = {}
    for name, cells in (("whole", 10_000_000), ("windowed", 10_000)):
        setup = lower(_case(cells), d)
        t = setup.terrain.terrain
        first_shape = (t.shape, t.x0 + (t.shape[1] - 1) * t.dx)  # cells, x of the last column
        mem = MemoryRun(stats=RunStats())
        mem.stats = run(setup, [_Keep(mem)])
        out[name] = (setup, first_shape, mem)
    return out


def test_window_starts_small_and_grows(runs):
    """The first window holds under 5 % of the raster's 600,000 cells (the
    margin plus the flow-scale bed's reach, 4 sigma = 16 m at 1 m spacing); by
    t = 6 s the block (1.8 m/s^2) has slid ~30 m, past the first window's edge, and the window has grown at least once,
    still holding under 10 % of the raster."""
    setup, first, mem = runs["windowed"]
    full = setup.terrain.full_shape[0] * setup.terrain.full_shape[1]
    assert full == 600_000
    (ny0, nx0), x_edge = first
    assert ny0 * nx0 < 0.05 * full
    assert setup.terrain.grows >= 1
    ny, nx = setup.terrain.terrain.shape
    assert ny * nx < 0.10 * full
    x = mem.last.phases["solid"]["position"][:, 0]
    assert x.max() > x_edge  # the block has run past the first window's edge
    assert mem.stats.removed.get("solid", 0) == 0


def test_windowed_run_equals_whole_raster_run(runs):
    """Same particles to 1e-7 m and m/s, same rasters where both grids overlap
    (the spline's prefilter runs along each row of its grid, so a window
    rounds the 866 m elevations differently from the whole raster: 2e-8 m
    after 6 s)."""
    _, _, whole = runs["whole"]
    setup_w, _, win = runs["windowed"]
    a, b = whole.last.phases["solid"], win.last.phases["solid"]
    assert np.abs(a["position"] - b["position"]).max() <= 1e-7
    assert np.abs(a["velocity"] - b["velocity"]).max() <= 1e-7
    acc_w = win.stats.outputs["rasters"]
    acc_f = whole.stats.outputs["rasters"]
    r0, c0 = setup_w.terrain.row0, setup_w.terrain.col0
    ny, nx = acc_w.max_h.shape
    sub = acc_f.max_h[r0:r0 + ny, c0:c0 + nx]
    assert np.abs(sub - acc_w.max_h).max() <= 1e-7
    assert acc_w.max_h.max() > 0.5
