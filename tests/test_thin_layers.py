"""A layer that thins to almost nothing neither runs away nor stops the run
(issue 12, item 4).

Four 20 m x 20 m squares, 5 cm thick, released at rest on a flat DTM (the
generated plane at 0.001 deg, 600 m x 600 m, 5 m cells; 1 cm of drop over
its length), no friction, spacing 2 m (400 particles), 200 s: the mass
spreads as a radial dam break until its particles are 0.2 mm thick (median
0.9 mm, 1/50 of the release) with smoothing lengths 15 times the initial.
Measured: 402 steps, the shortest 0.33 s; fastest particle 1.07 m/s;
largest head gain 0.055 m.

The bounds, exact for a dam break from rest on a flat bed: no particle is
faster than the Ritter front, 2 sqrt(g h0) = 1.40 m/s, and none gains more
head than the pressure can give, 2 h0 = 0.1 m (numerics/energy_line.py).
"""

from __future__ import annotations

import math

import numpy as np

from debrisflow.io.layout import SUCCESS
from debrisflow.verification.runner import run_dict

H0 = 0.05  # m
G = 9.81


def _spreading_squares(end=200.0):
    regions = [dict(region=dict(shape="rectangle", x_min=300 + 12 * sx - 10, x_max=300 + 12 * sx + 10,
                                y_min=12 * sy - 10, y_max=12 * sy + 10), height=H0, porosity=0.0)
               for sx in (-1, 1) for sy in (-1, 1)]
    return dict(
        dimension=2,
        bed=dict(type="dtm", generated=dict(name="plane", cell_size=5.0,
                                            parameters=dict(angle_deg=0.001, length=600.0, width=600.0))),
        phases=dict(solid=dict(density=2000.0)),
        initial=regions,
        numerics=dict(particle_spacing=2.0),
        time=dict(end=end, snapshot_interval=end / 4),
    )


def test_thin_spreading_layer_stays_bounded_and_runs_on():
    run = run_dict(_spreading_squares())
    st = run.stats
    assert st.status in SUCCESS and st.end_time == 200.0, st.message
    assert st.dt_min >= 0.1  # the step never collapses (measured 0.33 s)
    first, last = run.snapshots[0].phases["solid"], run.last.phases["solid"]
    assert last["flow_depth"].min() <= 1e-2 * H0  # thinned to almost nothing (measured 4.5e-3 h0)
    assert last["smoothing_length"].max() >= 10.0 * np.median(first["smoothing_length"])
    assert abs(last["volume"].sum() - first["volume"].sum()) <= 1e-12 * first["volume"].sum()
    for snap in run.snapshots:
        f = snap.phases["solid"]
        assert all(np.isfinite(a).all() for a in f.values() if isinstance(a, np.ndarray) and a.dtype.kind == "f")
    ritter = 2.0 * math.sqrt(G * H0)
    assert max(r.phases["solid"]["max_speed"] for r in run.monitor) <= ritter
    assert st.energy["excess"]["head_m"] <= 2.0 * H0, st.energy["excess"]
