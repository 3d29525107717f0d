"""Particle splitting at stretched 2D fronts (numerics/splitting.py)."""

from pathlib import Path

import numpy as np
import pytest

from debrisflow.config.schema import Case
from debrisflow.diagnostics import fronts
from debrisflow.numerics.splitting import N_DAUGHTERS, spacing_across, split, stretched
from debrisflow.verification.exact import relative_l1, ritter
from debrisflow.verification.runner import run_dict


def test_split_keeps_mass_momentum_and_centre():
    rng = np.random.default_rng(3)
    n = 50
    pos = rng.random((n, 2)) * 10
    vel = rng.normal(size=(n, 2))
    vel[0] = 0.0  # no velocity: split along x
    V = rng.random(n) + 0.5
    h = rng.random(n) + 0.1
    l = np.full(n, 0.3)
    idx = np.nonzero(rng.random(n) < 0.4)[0]
    idx = np.union1d(idx, [0])
    s_par = rng.random(idx.size) + 0.2
    P, U, W, L, L0, parent = split(pos, vel, V, h, l, l.copy(), idx, s_par, 1.2)
    assert P.shape[0] == n + (N_DAUGHTERS - 1) * idx.size
    assert W.sum() == pytest.approx(V.sum(), rel=1e-14)
    assert np.allclose((W[:, None] * U).sum(axis=0), (V[:, None] * vel).sum(axis=0), rtol=1e-13, atol=1e-13)
    assert np.allclose((W[:, None] * P).sum(axis=0), (V[:, None] * pos).sum(axis=0), rtol=1e-13)
    # every particle keeps its row; a split one's front daughter is appended
    kept = np.setdiff1d(np.arange(n), idx)
    assert np.array_equal(parent, np.concatenate([np.arange(n), idx]))
    assert np.array_equal(P[kept], pos[kept]) and np.array_equal(W[kept], V[kept])
    # daughters: half the volume each, l shrunk by sqrt(2), s_par / 2 apart along the velocity
    d = np.concatenate([idx, np.arange(n, P.shape[0])])
    assert np.allclose(W[d], V[parent[d]] / N_DAUGHTERS)
    assert np.allclose(L[d], 1.2 * np.sqrt(V[parent[d]] / N_DAUGHTERS / h[parent[d]]))
    gap = P[n:] - P[idx]
    assert np.allclose(np.hypot(gap[:, 0], gap[:, 1]), s_par / 2)
    e = vel[idx] / np.maximum(np.hypot(vel[idx, 0], vel[idx, 1]), 1e-300)[:, None]
    e[0] = (1.0, 0.0)
    assert np.allclose(gap[:, 0] * e[:, 1] - gap[:, 1] * e[:, 0], 0.0, atol=1e-12)


def _lattice(sx, sy, nx=7, ny=7):
    x, y = np.meshgrid(np.arange(nx) * sx, np.arange(ny) * sy)
    pos = np.ascontiguousarray(np.c_[x.ravel(), y.ravel()])
    n = pos.shape[0]
    r = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
    nbr = [np.nonzero(r[i] < 3.0 * max(sx, sy))[0] for i in range(n)]
    offs = np.concatenate([[0], np.cumsum([a.size for a in nbr])]).astype(np.int64)
    return pos, offs, np.concatenate(nbr).astype(np.int64)


def test_the_leading_particles_of_a_stretched_sheet_are_split_and_no_others():
    """Rows 0.05 m apart, particles 0.5 m apart along x, moving along x: the
    spacing across is the row distance and the particles count as stretched
    (extent along the flow A / s_perp = 0.5 m, 10x, taken as 4:1), but only
    the leading one of a row (no neighbour ahead within 45 deg of its
    velocity) is split: a particle with one ahead is not starved of
    neighbours along the flow. The same lattice moving along y is compressed
    along its velocity, not stretched; a square lattice (radial spreading)
    is not stretched either."""
    pos, offs, nbr = _lattice(0.5, 0.05)
    n = pos.shape[0]
    V, h = np.full(n, 0.5 * 0.05 * 0.2), np.full(n, 0.2)  # plan area = the lattice cell
    centre, lead = np.array([n // 2]), np.array([n // 2 + 3])  # row 3: columns 3 and 6 (the last)
    along_x = np.tile([2.0, 0.0], (n, 1))
    assert spacing_across(centre, pos, along_x, offs, nbr)[0] == pytest.approx(0.05)
    ok, s_par = stretched(lead, pos, along_x, V, h, offs, nbr)
    assert ok[0] and s_par[0] == pytest.approx(2.0 * np.sqrt(0.5 * 0.05))  # 10:1, clipped to 4:1
    ok, _ = stretched(centre, pos, along_x, V, h, offs, nbr)
    assert not ok[0]
    ok, _ = stretched(lead, pos, -along_x, V, h, offs, nbr)  # moving back: it trails, the others lead
    assert not ok[0]
    ok, _ = stretched(centre, pos, np.tile([0.0, 2.0], (n, 1)), V, h, offs, nbr)
    assert not ok[0]
    pos, offs, nbr = _lattice(0.2, 0.2)
    ok, _ = stretched(centre, pos, np.tile([1.0, 1.0], (n, 1)), np.full(n, 0.04 * 0.2), h, offs, nbr)
    assert not ok[0]
    ok, _ = stretched(centre, pos, np.zeros((n, 2)), V, h, offs, nbr)  # at rest: never
    assert not ok[0]


def _base(dimension, numerics):
    region = (dict(shape="interval", x_min=0, x_max=1) if dimension == 1 else
              dict(shape="rectangle", x_min=0, x_max=1, y_min=0, y_max=1))
    return dict(dimension=dimension, phases=dict(fluid=dict(density=1000.0)),
                initial=[dict(region=region, h_s=0, h_w=1)], numerics=numerics, time=dict(end=1.0))


def test_splitting_on_by_default():
    for d in (1, 2):
        assert Case.model_validate(_base(d, dict(particle_spacing=0.1))).numerics.splitting.enabled is True
        assert Case.model_validate(
            _base(d, dict(particle_spacing=0.1, splitting=dict(enabled=False)))).numerics.splitting.enabled is False


def test_1d_dry_column_front_split():
    """The paper's dry column (1D, 10 m deep, Coulomb 45 deg, dx = 0.05 m)
    to rest: without splitting its leading particle, 0.2 m deep, holds a
    200th of the column and the runout is 15.41 m against the reference
    18.0 m; splitting the leading particles longer than 32 dx (the 1D
    default) carries it to 15.86 m with 2 more particles (12 dx: 17.49 m,
    but V1 loses accuracy; docs/accuracy.md). Mass exact, each split a
    halving of its parent."""
    import yaml

    base = yaml.safe_load((Path(__file__).resolve().parents[1] / "cases" / "paper" / "dambreak_4_2_dry.yaml")
                          .read_text())
    base.pop("output")
    runs = {}
    for on in (False, True):
        runs[on] = run_dict(dict(base, numerics=dict(base["numerics"], splitting=dict(enabled=on))))
    front = {on: fronts(r.last.phases["solid"]["position"], r.last.phases["solid"]["height"],
                        r.last.phases["solid"]["volume"], np.array([1.0]), 0.01)[1] for on, r in runs.items()}
    f = runs[True].last.phases["solid"]
    assert runs[True].stats.status == "stopped_at_rest" and runs[True].stats.splits["solid"] > 0
    assert f["volume"].size == 200 + runs[True].stats.splits["solid"]
    assert f["volume"].sum() == pytest.approx(runs[False].last.phases["solid"]["volume"].sum(), rel=1e-12)
    assert front[False] < 15.6 and front[True] > front[False] + 0.3, front


def _channel_case(splitting):
    """Ritter dam break in a 0.5 m channel, dx = 0.05 m, t = 1 s (exact 1 cm front 5.32 m)."""
    W = 0.5
    return dict(
        dimension=2, phases=dict(fluid=dict(density=1000.0)),
        initial=[dict(region=dict(shape="rectangle", x_min=-10, x_max=0, y_min=0, y_max=W), h_s=0, h_w=1.0)],
        walls=[dict(type="polyline", points=[[-10, 0], [20, 0]]), dict(type="polyline", points=[[-10, W], [20, W]]),
               dict(type="polyline", points=[[-10, 0], [-10, W]])],
        numerics=dict(particle_spacing=0.05, splitting=splitting), time=dict(end=1.0))


def _channel(enabled):
    run = run_dict(_channel_case({} if enabled is None else dict(enabled=enabled)))
    f = run.last.phases["fluid"]
    front = fronts(f["position"][:, :1], f["height"], f["volume"], np.array([1.0]), 0.01)[1]
    return run, f, front


def test_splitting_carries_the_stalled_channel_front():
    """The 2D defaults (Wendland C2, smoothing ratio 2): without splitting the
    channel's thin part stalls, its leading particles 0.14 m deep at 4.07 m
    against the exact 1 cm front 5.32 m; with the default splitting the 1 cm
    front is at 5.29 m (asserted within 3 %) and the relative L1 error of
    depth falls from 9.9e-3 to 7.3e-3 (asserted <= 8e-3), with 2.5 % more
    particles. Mass and particle bookkeeping exact, every particle in the
    channel."""
    _, f_off, front_off = _channel(False)
    run, f_on, front_on = _channel(None)
    assert front_off < 4.3
    assert abs(front_on / 5.32 - 1.0) <= 0.03
    x = f_on["position"][:, 0]
    assert relative_l1(f_on["height"], ritter(x, run.last.time)[0], f_on["volume"]) <= 8.0e-3
    assert 0 < run.stats.splits["fluid"] <= 2000 * 2
    assert f_on["volume"].size == 2000 + (N_DAUGHTERS - 1) * run.stats.splits["fluid"]
    assert f_on["volume"].sum() == pytest.approx(f_off["volume"].sum(), rel=1e-12)
    assert f_on["position"][:, 1].min() >= 0.0 and f_on["position"][:, 1].max() <= 0.5


def test_splitting_stops_at_its_particle_budget():
    """max_particles_factor bounds the count: at 1.05 the channel ends with at
    most 2,100 particles (the most stretched split first)."""
    run = run_dict(_channel_case(dict(enabled=True, area_ratio=2.0, max_particles_factor=1.05)))
    assert 2000 < run.last.phases["fluid"]["volume"].size <= 2100
