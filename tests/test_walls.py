"""Unit checks of the wall treatment (numerics/walls.py): a particle never
ends a step outside the walls, and mirror ghosts are made once per wall."""

import numpy as np
import pytest

from debrisflow.numerics.walls import enforce, first_leak, make_ghosts

NO_1D = np.empty(0)
NO_CORNERS = np.empty((0, 2), dtype=np.int64)


def _segs(points, closed=False):
    pts = list(points) + ([points[0]] if closed else [])
    return np.array([[p[0], p[1], q[0], q[1]] for p, q in zip(pts[:-1], pts[1:])], dtype=float)


def _enforce(segs, old, new, vel=None):
    old = np.atleast_2d(np.asarray(old, dtype=float)).copy()
    pos = np.atleast_2d(np.asarray(new, dtype=float)).copy()
    v = np.ones_like(pos) if vel is None else np.atleast_2d(np.asarray(vel, dtype=float)).copy()
    hits = enforce(pos, v, old, NO_1D, segs)
    return pos, v, hits


CHANNEL = np.array([[-10.0, 0.0, 20.0, 0.0], [-10.0, 0.5, 20.0, 0.5], [-10.0, 0.0, -10.0, 0.5]])


@pytest.mark.parametrize("order", [[0, 1, 2], [2, 1, 0]])
def test_enforce_corner_exit_through_outer_quadrant(order):
    """The step that leaked in the 2D channel (separate walls y = 0 and
    x = -10, values from the run): the path leaves the corner into x < -10,
    y < 0. Each line's crossing lies beyond the other segment's end, so the
    old one-pass test reflected one coordinate only and left the particle at
    y = -0.003, outside for good. Now both are reflected, whatever the
    segment order, and both velocity components are zeroed."""
    old = [-9.99764870e00, 2.35133073e-03]
    new = [-1.0003038e01, -3.0378962e-03]
    pos, v, hits = _enforce(CHANNEL[order], old, new, vel=[[-1.0, -0.77]])
    assert hits == 2
    assert pos[0, 0] == pytest.approx(-20.0 - new[0], abs=1e-12)
    assert pos[0, 1] == pytest.approx(-new[1], abs=1e-12)
    assert np.all(v == 0.0)


def test_enforce_bounces_between_close_walls():
    """A step longer than the channel is wide is reflected back and forth:
    y 0.05 -> 0.32 between walls at 0 and 0.1 ends at 0.08 (three bounces)."""
    segs = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.1, 1.0, 0.1]])
    pos, v, hits = _enforce(segs, [0.5, 0.05], [0.5, 0.32], vel=[[0.3, 5.0]])
    assert hits == 3
    assert pos[0, 1] == pytest.approx(0.08, abs=1e-12)
    assert v[0, 0] == 0.3 and v[0, 1] == 0.0


def test_enforce_landing_on_wall_and_through_vertex():
    """A step ending exactly on a wall is kept a hair inside (so that the next
    step's side is known) and the next step out is caught; a step through a
    vertex exactly ends inside the corner."""
    segs = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    pos, _, hits = _enforce(segs, [0.5, 0.1], [0.5, 0.0])
    assert hits == 1 and 0.0 < pos[0, 1] < 1e-9
    pos2, _, hits = _enforce(segs, pos[0], [0.5, -0.05])
    assert hits == 1 and pos2[0, 1] > 0.0
    pos, _, _ = _enforce(segs, [0.5, 0.5], [-0.5, -0.5])
    assert pos[0, 0] >= 0.0 and pos[0, 1] >= 0.0


def _inside_polygon(p, verts):
    x, y = p[:, 0], p[:, 1]
    inside = np.zeros(len(p), dtype=bool)
    for i in range(len(verts)):
        (x1, y1), (x2, y2) = verts[i], verts[(i + 1) % len(verts)]
        cond = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= cond & (x < xc)
    return inside


@pytest.mark.parametrize("shape", ["box", "L", "wedge"])
def test_enforce_random_steps_never_end_outside(shape):
    """20,000 random steps from inside a closed polyline (a box, an L with a
    re-entrant corner, a 30 deg wedge), up to 1.5 times the domain size, many
    aimed at the vertices: every particle ends inside."""
    verts = {
        "box": [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]],
        "L": [[0.0, 0.0], [2.0, 0.0], [2.0, 0.5], [0.7, 0.5], [0.7, 1.5], [0.0, 1.5]],
        "wedge": [[0.0, 0.0], [2.0, 0.0], [2.0 * np.cos(np.pi / 6), 2.0 * np.sin(np.pi / 6)]],
    }[shape]
    verts = np.array(verts)
    segs = _segs(verts, closed=True)
    rng = np.random.default_rng(7)
    n = 20_000
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    old = lo + rng.uniform(0, 1, (4 * n, 2)) * (hi - lo)
    old = old[_inside_polygon(old, verts)][:n]
    size = float((hi - lo).max())
    step = rng.normal(0, 1, old.shape) * (size * 10.0 ** rng.uniform(-4, np.log10(1.5), (old.shape[0], 1)))
    aim = rng.uniform(size=old.shape[0]) < 0.3  # aim at a vertex, to land on or beyond it
    vtx = verts[rng.integers(0, len(verts), old.shape[0])]
    new = np.where(aim[:, None], old + (vtx - old) * rng.uniform(0.999, 1.5, (old.shape[0], 1)), old + step)
    pos, v, hits = _enforce(segs, old, new, vel=np.ones_like(old))
    assert hits > 0
    assert np.all(_inside_polygon(pos, verts)), pos[~_inside_polygon(pos, verts)][:5]


def test_enforce_1d_two_walls_and_landing():
    """1D: a step across both of two close walls is reflected back inside; a
    step ending on a wall is kept on its side."""
    walls = np.array([0.0, 0.1])
    pos = np.array([[0.05, 0.0], [0.05, 0.0]])
    old = pos.copy()
    pos[0, 0] = 0.32
    pos[1, 0] = 0.0
    vel = np.ones_like(pos)
    hits = enforce(pos, vel, old, walls, np.empty((0, 4)))
    assert hits == 4
    assert pos[0, 0] == pytest.approx(0.08, abs=1e-12) and 0.0 < pos[1, 0] < 1e-9
    assert np.all(vel[:, 0] == 0.0)


# ------------------------------------------------------------------ ghosts
def _ghost_set(pos, segs, corners, reach):
    gp, gm, par = make_ghosts(pos, NO_1D, segs, corners, reach)
    return gp, gm, par


def test_ghosts_collinear_split_equal_unsplit():
    """A straight wall split into collinear segments (vertex at x = 1) makes
    exactly the ghosts of the unsplit wall, each once, even with the corner
    pair listed (collinear joints get no double mirror); before, particles
    within reach of the vertex were mirrored twice and got a ghost on
    themselves (h = 2.01 m next to the vertex of a lake at rest)."""
    rng = np.random.default_rng(3)
    pos = np.column_stack([rng.uniform(0.0, 2.0, 500), rng.uniform(0.0, 0.5, 500)])
    one = np.array([[0.0, 0.0, 2.0, 0.0]])
    two = np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 2.0, 0.0]])
    g1, m1, p1 = _ghost_set(pos, one, NO_CORNERS, 0.3)
    g2, m2, p2 = _ghost_set(pos, two, np.array([[0, 1]]), 0.3)
    assert np.array_equal(np.sort(p1), np.sort(p2))
    o1, o2 = np.argsort(p1), np.argsort(p2)
    assert np.allclose(g1[o1], g2[o2], atol=1e-15) and np.allclose(m1[o1], m2[o2])
    assert np.array_equal(np.unique(p2), p2[np.argsort(p2)])  # each parent once
    assert p1.size == np.count_nonzero(pos[:, 1] < 0.3)


def test_ghosts_corner_images():
    """Right-angle corner: particles near both walls get the double mirror
    (the point reflection through the vertex) with the velocity map -I; a 135
    deg joint gets none (its image would fall back into the flow)."""
    pos = np.array([[0.1, 0.2], [0.5, 0.05], [0.8, 0.8]])
    right = _segs([[2.0, 0.0], [0.0, 0.0], [0.0, 2.0]])
    gp, gm, par = _ghost_set(pos, right, np.array([[0, 1]]), 0.3)
    double = par[len(par) - 1]
    assert par.size == 2 + 1 + 1  # two below the bottom, one behind the back wall, one double
    assert double == 0 and np.allclose(gp[-1], [-0.1, -0.2]) and np.allclose(gm[-1], -np.eye(2))
    obtuse = _segs([[2.0, 0.0], [0.0, 0.0], [-1.0, 1.0]])
    gp, gm, par = _ghost_set(pos, obtuse, np.array([[0, 1]]), 0.3)
    d = np.hypot(*(gp[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    assert d.min() > 1e-6  # no ghost on a particle
    assert par.size == 2 + 1  # two below the bottom, one across the oblique wall, no double


def test_first_leak_names_the_particle_and_the_segment():
    """The run-time leak check in 2D: four segments of a 10 m box and a far
    one; paths inside give (-1, -1); a path out through the third segment
    (x = 10) is reported with the particle's row and that segment's index
    (the far segment, out of every path's reach, is left out of the test
    but not out of the numbering); 1D: a wall point crossed."""
    segs = np.array([[0.0, 0.0, 10.0, 0.0], [100.0, 0.0, 100.0, 10.0], [10.0, 0.0, 10.0, 10.0],
                     [10.0, 10.0, 0.0, 10.0], [0.0, 10.0, 0.0, 0.0]])
    none = np.empty(0)
    old = np.array([[5.0, 5.0], [9.0, 2.0], [1.0, 1.0]])
    inside = old + np.array([[1.0, 0.0], [0.5, 0.5], [-0.5, 0.0]])
    assert first_leak(inside, old, none, segs) == (-1, -1)
    out = inside.copy()
    out[1] = [10.5, 2.0]
    assert first_leak(out, old, none, segs) == (1, 2)
    assert first_leak(np.array([[1.0, 0.0], [3.5, 0.0]]), np.array([[1.0, 0.0], [2.5, 0.0]]),
                      np.array([0.0, 3.0]), np.empty((0, 4))) == (1, 1)
