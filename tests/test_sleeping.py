"""Sleeping particles (numerics/sleep.py, engine.py): a deposit held at rest
is skipped until something moves near it, and the answer does not change.

The case: cases/skipping/pile_and_surge.yaml (a pile on a flat that collapses
and stops within about 2 s, a block that arrives from the slope at about 5 s,
runs into the pile and pushes it, all at rest at 12.5 s), here at dx = 0.5 m;
benchmarks/sleeping.py runs it at the case's 0.25 m for the wall times.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from debrisflow.numerics.sleep import near_any
from debrisflow.verification.runner import run_dict, run_file

CASE = Path(__file__).resolve().parents[1] / "cases" / "skipping" / "pile_and_surge.yaml"
DX = 0.5


def pile_and_surge(sleeping: bool):
    return run_file(CASE, [f"numerics.particle_spacing={DX}", f"numerics.sleeping.enabled={str(sleeping).lower()}"])


def test_near_any_matches_brute_force():
    rng = np.random.default_rng(7)
    for nq, ns in ((300, 400), (50, 1), (1, 50)):
        q = rng.uniform(0.0, 40.0, (nq, 2))
        s = rng.uniform(0.0, 40.0, (ns, 2))
        qr = rng.uniform(0.1, 1.5, nq)
        sr = rng.lognormal(-1.0, 1.0, ns)  # radii over a wide range (several grid levels)
        ext = rng.uniform(0.0, 2.0, ns) * (rng.uniform(size=ns) < 0.5)
        d = np.sqrt(((q[:, None, :] - s[None, :, :]) ** 2).sum(axis=2))
        expect = (d < np.maximum(qr[:, None], sr[None, :]) + ext[None, :]).any(axis=1)
        got = near_any(q, qr, s, sr, ext)
        assert np.array_equal(got, expect)
        if nq > 1 and ns > 1:  # both outcomes occur
            assert 0 < expect.sum() < nq
    assert near_any(np.zeros((3, 2)), np.ones(3), np.zeros((0, 2)), np.zeros(0), np.zeros(0)).tolist() == [False] * 3


def test_sleeping_deposit_gives_the_same_answer_with_fewer_particle_steps():
    """The pile sleeps, the block wakes the part it reaches and pushes, all
    stops: the same steps, positions and flow depths as with sleeping off, to
    1e-3 dx and 1 mm (measured 4e-9 m at dx = 0.5 m; 6.5e-4 m at 0.25 m in
    benchmarks/results/sleeping.md, where changing the CFL number from 1.0
    to 0.95 moves particles by 0.28 m), with 9.3 % of the particle-steps
    skipped (asserted: 5 %). The share is small because the run is short:
    150 steps on the flow-scale bed (bed.smoothing auto), where the raw 0.5 m
    cells (smoothing 0) take 568, 65 % of them asleep."""
    full = pile_and_surge(False)
    lazy = pile_and_surge(True)
    for r in (full, lazy):
        assert r.stats.status == "stopped_at_rest", r.stats.message
    assert full.stats.asleep_particle_steps == 0 and full.stats.woken == 0
    assert lazy.stats.steps == full.stats.steps
    assert lazy.stats.particle_steps == full.stats.particle_steps
    assert lazy.stats.asleep_particle_steps >= 0.05 * lazy.stats.particle_steps
    assert lazy.stats.woken > 0  # the surge woke part of the pile
    assert "skipped asleep" in lazy.stats.message
    assert len(full.snapshots) == len(lazy.snapshots) >= 4
    for a, b in zip(full.snapshots, lazy.snapshots):
        assert abs(a.time - b.time) < 1e-6
        fa, fb = a.phases["solid"], b.phases["solid"]
        assert np.abs(fa["position"] - fb["position"]).max() <= 1e-3 * DX
        assert np.abs(fa["flow_depth"] - fb["flow_depth"]).max() <= 1e-3
    # the block really reached the pile: some of the pile, at rest at 5 s (before it arrives), was pushed after that
    pile = full.snapshots[0].phases["solid"]["position"][:, 0] > 0.0
    n0 = pile.size  # the released particles keep their rows when a front splits
    at5 = next(s for s in full.snapshots if abs(s.time - 5.0) < 1e-9).phases["solid"]["position"][:n0]
    pushed = np.abs(full.last.phases["solid"]["position"][:n0] - at5).max(axis=1)[pile]
    assert pushed.max() > 0.05 and (pushed > 1e-3).sum() >= 10  # measured: up to 0.099 m


def _layer_and_block(sleeping: bool):
    """1D, a 25 deg plane, Coulomb 30 deg (held at rest with load tan 25 / tan 30 = 0.81): a layer
    0.5 m thick on [0, 10] m at rest from the start, and a block 0.5 m thick on [-7, -6] m sliding
    down at 4 m/s into it."""
    return run_dict(dict(
        dimension=1, bed=dict(type="inclined_plane", angle_deg=25.0),
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=30.0),
                               basal_normal_stress="total")),
        initial=[dict(region=dict(shape="interval", x_min=0.0, x_max=10.0), h_s=0.5, h_w=0.0),
                 dict(region=dict(shape="interval", x_min=-7.0, x_max=-6.0), h_s=0.5, h_w=0.0, velocity=[4.0])],
        numerics=dict(particle_spacing=0.05, sleeping=dict(enabled=sleeping)),
        time=dict(end=20.0, snapshot_interval=1.0, stop={})))


def test_a_block_arriving_wakes_the_layer_it_pushes():
    """The layer falls asleep at once; the block reaches it after about a
    second and pushes 126 of its 200 particles up to 3 m further: the
    sleepers in its way must wake in time. Same answer as with sleeping off
    to 1e-5 m (measured 1.8e-7 m), with 59 % of the particle-steps asleep;
    had the sleepers not woken, the answer would differ by 2.2 m (measured
    with the wake test switched off)."""
    full, lazy = _layer_and_block(False), _layer_and_block(True)
    assert full.stats.status == lazy.stats.status == "stopped_at_rest"
    assert lazy.stats.steps == full.stats.steps
    assert lazy.stats.asleep_particle_steps >= 0.4 * lazy.stats.particle_steps
    assert lazy.stats.woken >= 50
    for a, b in zip(full.snapshots, lazy.snapshots):
        assert np.abs(a.phases["solid"]["position"] - b.phases["solid"]["position"]).max() <= 1e-5
    layer = full.snapshots[0].phases["solid"]["position"][:, 0] > -0.01
    moved = np.abs(full.last.phases["solid"]["position"] - full.snapshots[1].phases["solid"]["position"])[layer, 0]
    assert moved.max() > 1.0 and (moved > 1e-3).sum() > 100


def test_sleeping_with_erosion_same_answer():
    """The pile case with an erodible bed (growth rate 0.02 1/m, 0.3 m deep):
    the entrainment runs under the moving particles only, so sleeping changes
    neither the deposit (1e-4 m asserted, measured 1.3e-6) nor the eroded
    volume (1e-6 relative asserted, measured 1.7e-8), with 11.6 % of the
    particle-steps asleep (asserted 5 %; few steps on the flow-scale bed, as
    above)."""
    ero = 'erosion={"law": "growth_rate", "growth_rate": 0.02, "erodible_depth": 0.3, "bed_porosity": 0.0}'
    full = run_file(CASE, [f"numerics.particle_spacing={DX}", ero, "numerics.sleeping.enabled=false"])
    lazy = run_file(CASE, [f"numerics.particle_spacing={DX}", ero])
    assert full.stats.steps == lazy.stats.steps
    assert lazy.stats.asleep_particle_steps >= 0.05 * lazy.stats.particle_steps
    va, vb = full.stats.eroded_volume["solid"], lazy.stats.eroded_volume["solid"]
    assert va > 1.0 and abs(va - vb) <= 1e-6 * va
    for a, b in zip(full.snapshots, lazy.snapshots):
        assert np.abs(a.phases["solid"]["position"] - b.phases["solid"]["position"]).max() <= 1e-4
