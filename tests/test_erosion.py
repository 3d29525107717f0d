"""Bed erosion: the pointwise laws (physics.erosion) and the grid-based step
(numerics.erosion_step): exact mass balance, depth limit, split, momentum,
growth law dV/ds = E V."""

import math

import numpy as np
import pytest

from debrisflow.io.rasters import RasterAccumulator
from debrisflow.numerics.erosion_step import ErosionGrid, erode
from debrisflow.physics import erosion as law
from debrisflow.terrain import Terrain

RHO = {"solid": 2650.0, "fluid": 1000.0}


def flat(nx, ny, dx, x0=0.0, y0=None):
    y0 = (ny - 1) * dx if y0 is None else y0
    return Terrain(z=np.zeros((ny, nx)), x0=x0, y0=y0, dx=dx, crs="")


def particles(rng, n, box, speed=(1.0, 5.0)):
    """Random particles with a velocity along a random direction."""
    s = rng.uniform(*speed, n)
    ang = rng.uniform(0, 2 * math.pi, n)
    return {"x": rng.uniform(box[0], box[1], n), "y": rng.uniform(box[2], box[3], n),
            "V": rng.uniform(0.5, 1.5, n), "l": rng.uniform(0.5, 2.5, n),
            "vx": s * np.cos(ang), "vy": s * np.sin(ang), "speed": s}


def lattice(x_range, y_range, dxp, h, u, eta=1.5):
    X, Y = np.meshgrid(np.arange(*x_range, dxp), np.arange(*y_range, dxp))
    n = X.size
    return {"x": X.ravel().copy(), "y": Y.ravel().copy(), "V": np.full(n, h * dxp * dxp),
            "l": np.full(n, eta * dxp), "vx": np.full(n, float(u)), "vy": np.zeros(n), "speed": np.full(n, float(u))}


def momentum(ph):
    return np.array([(ph["V"] * ph["vx"]).sum(), (ph["V"] * ph["vy"]).sum()])


@pytest.mark.parametrize("name,lid", sorted(law.EROSION_LAWS.items()))
def test_every_law_through_the_dispatcher(name, lid):
    """Each registered law is reachable by the dispatcher: Hungr e_R = E H |v|
    (0.02 1/m * 1.5 m * 4 m/s = 0.12 m/s), none 0; both 0 at rest."""
    expect = {"hungr": 0.02 * 1.5 * 4.0, "none": 0.0}[name]
    assert law.erosion_rate(lid, 0.02, 1.5, 4.0) == pytest.approx(expect, rel=1e-15, abs=0)
    assert law.erosion_rate(lid, 0.02, 1.5, 0.0) == 0.0


def test_mass_balance_exact_and_momentum_kept():
    """Two random phases over a bed with random depth, E and n_b, partly off
    the grid, 20 steps: particle volume gained = bed volume lost to 1e-12 per
    phase and in total (the returned volumes too); each phase's momentum
    unchanged to 1e-12; no negative remaining depth."""
    rng = np.random.default_rng(10)
    grid = flat(30, 25, 1.0)
    depth = rng.uniform(0.0, 0.5, (25, 30))
    depth[:5] = np.nan
    E = rng.uniform(0.0, 0.05, (25, 30))
    eg = ErosionGrid(grid, depth, E, rng.uniform(0.2, 0.5, (25, 30)), RHO)
    d0 = eg.remaining.copy()
    phases = {"solid": particles(rng, 800, (-2, 32, -2, 27)), "fluid": particles(rng, 500, (5, 25, 0, 20))}
    V0 = {k: ph["V"].sum() for k, ph in phases.items()}
    P0 = {k: momentum(ph) for k, ph in phases.items()}
    got = {k: 0.0 for k in phases}
    for _ in range(20):
        out = erode(eg, phases, 0.1)
        for k in got:
            got[k] += out[k]
    lost = (d0 - eg.remaining).sum() * grid.dx**2
    gained = sum(ph["V"].sum() - V0[k] for k, ph in phases.items())
    assert lost > 0.05 * sum(V0.values())  # a strong test: the flow grew by over 5%
    assert abs(gained - lost) < 1e-12 * lost and abs(eg.bed_volume_lost - lost) < 1e-12 * lost
    for k, ph in phases.items():
        assert abs(ph["V"].sum() - V0[k] - got[k]) < 1e-12 * got[k]
        assert got[k] == pytest.approx(eg.eroded_volume[k], rel=1e-14)
        assert np.abs(momentum(ph) - P0[k]).max() < 1e-12 * np.abs(P0[k]).max()
    assert (eg.remaining >= 0.0).all() and (eg.eroded[:5] == 0.0).all()
    # speed stays the magnitude of (vx, vy)
    ph = phases["solid"]
    assert np.allclose(ph["speed"], np.hypot(ph["vx"], ph["vy"]), rtol=1e-14)


def test_limited_by_the_erodible_depth_and_zero_where_none():
    """E dt large: each cell loses exactly its erodible depth (0.01 m) and no
    more; cells with E = 0 or depth 0 lose nothing; a flow at rest erodes nothing."""
    grid = flat(20, 20, 1.0)
    E = np.full((20, 20), 5.0)
    E[:, :10] = 0.0  # west half not erodible by E
    depth = np.full((20, 20), 0.01)
    depth[15:] = 0.0  # southern rows: no erodible depth
    eg = ErosionGrid(grid, depth, E, 0.3, {"solid": 2650.0})
    ph = lattice((0.0, 20.0), (0.0, 20.0), 0.5, 1.0, u=0.0)
    V0 = ph["V"].copy()
    erode(eg, {"solid": ph}, 1.0)
    assert np.array_equal(ph["V"], V0) and (eg.eroded == 0).all()  # at rest
    ph["vx"][:] = ph["speed"][:] = 3.0
    for _ in range(3):
        erode(eg, {"solid": ph}, 1.0)
    assert (eg.eroded[:15, 10:] == 0.01).all() and (eg.remaining[:15, 10:] == 0.0).all()
    assert (eg.eroded[:, :10] == 0.0).all() and (eg.eroded[15:] == 0.0).all()
    assert ph["V"].sum() - V0.sum() == pytest.approx(0.01 * 15 * 10, rel=1e-12)


def test_split_by_bed_porosity_and_single_phase_cells():
    """Co-located solid and fluid: solid gains (1 - n_b), fluid n_b of the
    eroded volume (n_b = 0.35) to 1e-12. Solid only in the west half and fluid
    only in the east half, far apart: each half's eroded volume goes entirely to
    its phase. One-phase case: all to it."""
    grid = flat(40, 20, 1.0)
    eg = ErosionGrid(grid, 1.0, 0.02, 0.35, RHO)
    s = lattice((5.0, 35.0), (5.0, 15.0), 0.5, 1.0, u=2.0)
    f = lattice((5.0, 35.0), (5.0, 15.0), 0.5, 0.5, u=2.0)
    out = erode(eg, {"solid": s, "fluid": f}, 0.1)
    tot = out["solid"] + out["fluid"]
    assert tot > 0 and out["solid"] / tot == pytest.approx(0.65, rel=1e-12)
    eg = ErosionGrid(grid, 1.0, 0.02, 0.35, RHO)
    s = lattice((2.0, 14.0), (5.0, 15.0), 0.5, 1.0, u=2.0)
    f = lattice((26.0, 38.0), (5.0, 15.0), 0.5, 1.0, u=2.0)
    Vs, Vf = s["V"].sum(), f["V"].sum()
    out = erode(eg, {"solid": s, "fluid": f}, 0.1)
    west, east = eg.eroded[:, :20].sum(), eg.eroded[:, 20:].sum()
    assert west > 0 and east > 0
    assert s["V"].sum() - Vs == pytest.approx(west, rel=1e-12)
    assert f["V"].sum() - Vf == pytest.approx(east, rel=1e-12)
    assert out["solid"] == pytest.approx(west, rel=1e-12) and out["fluid"] == pytest.approx(east, rel=1e-12)
    eg = ErosionGrid(grid, 1.0, 0.02, 0.35, {"fluid": 1000.0})
    out = erode(eg, {"fluid": f}, 0.1)
    assert out["fluid"] == pytest.approx(eg.bed_volume_lost, rel=1e-12) and out["fluid"] > 0


def test_growth_law_on_a_moving_uniform_layer():
    """A uniform solid layer (h = 1 m, dxp = 0.7 m, not commensurate with the
    1 m cells) moving east at s = 5 m/s over an unlimited bed, E = 0.01 1/m,
    dt = 0.01 s, 1000 steps (50 m): each particle grows by (1 + E s dt) per
    step whatever the local thickness (to 1e-12), which approximates
    dV/ds = E V, V = V0 exp(E s t), to n (E s dt)^2 / 2 = 1.25e-4 relative."""
    E, u, dt, n = 0.01, 5.0, 0.01, 1000
    grid = flat(100, 20, 1.0)
    eg = ErosionGrid(grid, 1e3, E, 0.3, {"solid": 2650.0})
    ph = lattice((5.0, 25.0), (5.0, 15.0), 0.7, 1.0, u=u)
    V0 = ph["V"].copy()
    for _ in range(n):
        erode(eg, {"solid": ph}, dt)
        ph["x"] += ph["vx"] * dt  # the speed drops as the layer grows...
        ph["vx"][:] = ph["speed"][:] = u  # ...but here the flow is held at constant speed
    ratio = ph["V"] / V0
    assert np.allclose(ratio, (1 + E * u * dt) ** n, rtol=1e-12, atol=0)
    assert abs(ratio.mean() / math.exp(E * u * dt * n) - 1) < 1.3e-4
    assert abs(ph["V"].sum() - V0.sum() - eg.bed_volume_lost) < 1e-12 * eg.bed_volume_lost


def test_regrid_and_erosion_raster(tmp_path):
    """Growing the window keeps the eroded and remaining depths in their cells;
    new cells get the constructor's numbers; the accumulator writes
    erosion_depth.tif and reports the eroded volume."""
    import rasterio

    small = flat(20, 10, 1.0, x0=0.0, y0=9.0)
    big = flat(30, 16, 1.0, x0=-4.0, y0=12.0)  # small = big[3:13, 4:24]
    eg = ErosionGrid(small, 0.5, 0.02, 0.3, {"solid": 2650.0})
    ph = lattice((3.0, 10.0), (3.0, 7.0), 0.5, 1.0, u=2.0)
    erode(eg, {"solid": ph}, 0.5)
    er, rem = eg.eroded.copy(), eg.remaining.copy()
    eg.regrid(big, 3, 4)
    assert np.array_equal(eg.eroded[3:13, 4:24], er) and np.array_equal(eg.remaining[3:13, 4:24], rem)
    assert (eg.remaining[:3] == 0.5).all() and (eg.eroded[:3] == 0).all() and (eg.E[:, :4] == 0.02).all()
    acc = RasterAccumulator(big, {"solid": 2650.0}, 0.01)
    acc.erosion = eg
    acc.set_release({"solid": ph})
    path = [p for p in acc.write(tmp_path) if p.name == "erosion_depth.tif"][0]
    with rasterio.open(path) as src:
        vol = src.read(1).astype(np.float64).sum()
    assert vol == pytest.approx(eg.bed_volume_lost, rel=1e-6) and vol > 0
    assert acc.summary()["eroded_volume_m3"] == pytest.approx(eg.bed_volume_lost, rel=1e-14)
    acc2 = RasterAccumulator(small, {"solid": 2650.0}, 0.01)
    acc2.erosion = eg
    with pytest.raises(ValueError, match="erosion grid"):
        acc2.write(tmp_path / "x")


def test_in_place_arrays_are_required():
    """A list (or an int array) would silently not be updated: refused."""
    grid = flat(10, 10, 1.0)
    eg = ErosionGrid(grid, 0.5, 0.02, 0.3, {"solid": 2650.0})
    ph = lattice((3.0, 6.0), (3.0, 6.0), 0.5, 1.0, u=2.0)
    ph["vx"] = list(ph["vx"])
    with pytest.raises(TypeError, match="vx"):
        erode(eg, {"solid": ph}, 0.1)
