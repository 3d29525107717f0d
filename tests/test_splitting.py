"""Particle splitting at stretched 2D fronts (numerics/splitting.py)."""

import numpy as np
import pytest

from debrisflow.diagnostics import fronts
from debrisflow.numerics.splitting import N_DAUGHTERS, split
from debrisflow.verification.runner import run_dict


def test_split_keeps_mass_momentum_and_centre():
    rng = np.random.default_rng(3)
    n = 50
    pos = rng.random((n, 2)) * 10
    vel = rng.normal(size=(n, 2))
    V = rng.random(n) + 0.5
    h = rng.random(n) + 0.1
    l = np.full(n, 0.3)
    mask = rng.random(n) < 0.4
    P, U, W, L, L0, parent = split(pos, vel, V, h, l, l.copy(), mask, 1.2)
    assert P.shape[0] == n + 6 * mask.sum()
    assert W.sum() == pytest.approx(V.sum(), rel=1e-14)
    assert np.allclose((W[:, None] * U).sum(axis=0), (V[:, None] * vel).sum(axis=0), rtol=1e-13, atol=1e-13)
    assert np.allclose((W[:, None] * P).sum(axis=0), (V[:, None] * pos).sum(axis=0), rtol=1e-13)
    # daughters: a seventh of the volume each, smoothing length shrunk by sqrt(7)
    d = np.nonzero(np.isin(parent, np.nonzero(mask)[0]))[0]
    assert np.allclose(W[d], V[parent[d]] / N_DAUGHTERS)
    assert np.allclose(L[d], 1.2 * np.sqrt(V[parent[d]] / N_DAUGHTERS / h[parent[d]]))


def test_splitting_rejected_in_1d():
    from debrisflow.config.schema import Case

    with pytest.raises(ValueError, match="splitting.enabled is for 2D"):
        Case.model_validate(dict(dimension=1, phases=dict(fluid=dict(density=1000.0)),
                                 initial=[dict(region=dict(shape="interval", x_min=0, x_max=1), h_s=0, h_w=1)],
                                 numerics=dict(particle_spacing=0.1, splitting=dict(enabled=True)),
                                 time=dict(end=1.0)))


def _channel(enabled):
    """Ritter dam break in a 0.5 m channel, dx = 0.05 m, t = 1 s (exact 1 cm front 5.32 m)."""
    W = 0.5
    run = run_dict(dict(
        dimension=2, phases=dict(fluid=dict(density=1000.0)),
        initial=[dict(region=dict(shape="rectangle", x_min=-10, x_max=0, y_min=0, y_max=W), h_s=0, h_w=1.0)],
        walls=[dict(type="polyline", points=[[-10, 0], [20, 0]]), dict(type="polyline", points=[[-10, W], [20, W]]),
               dict(type="polyline", points=[[-10, 0], [-10, W]])],
        numerics=dict(particle_spacing=0.05, kernel="cubic_spline", smoothing_ratio=1.2,
                      splitting=dict(enabled=enabled)), time=dict(end=1.0)))
    f = run.last.phases["fluid"]
    front = fronts(f["position"][:, :1], f["height"], f["volume"], np.array([1.0]), 0.01)[1]
    return run, f, front


def test_splitting_carries_the_stalled_channel_front():
    """Cubic spline, smoothing ratio 1.2: without splitting the channel front
    stalls about 2 m short of the exact 1 cm front (5.32 m); with it the front
    gets there (measured 6.6 m, the noise of the daughters thickens the tip).
    Mass and particle bookkeeping exact."""
    _, f_off, front_off = _channel(False)
    run, f_on, front_on = _channel(True)
    assert front_off < 4.0
    assert 5.0 < front_on < 7.5
    assert run.stats.splits.get("fluid", 0) > 0
    assert f_on["volume"].size == 2000 + 6 * run.stats.splits["fluid"]
    assert f_on["volume"].sum() == pytest.approx(f_off["volume"].sum(), rel=1e-12)
    assert f_on["position"][:, 1].min() >= 0.0 and f_on["position"][:, 1].max() <= 0.5
