"""Each particle's energy budget on a terrain: no speed the terrain did not
give, and the energy line of the mass.

**The bound.** A particle that starts at bed elevation z0 with speed v0 and
slides alone without friction reaches at most the speed
sqrt(v0^2 + 2 g (z0 - z)) at bed elevation z; friction only takes energy
away. In a flow, pressure and drag also pass energy between particles that
touch (share a kernel support): a faster mass from higher up pushes the
slower one ahead of it, and a particle released low down may then move with
the head of one released higher. So each particle carries its *source head*
Z*: its start head z0 + v0^2/(2 g) at release, and at every step start the
largest Z* among itself and the particles it touches (both phases; a
daughter inherits its parent's). Energy only flows through contact, so a
particle's head exceeds its source head only by what the pressure passes
it, its excess:

    excess = v^2 / (2 g) + z - Z*

with v the speed along the surface. z is the flow-scale bed's elevation
(terrain.Terrain.sample), the one whose slope drives the particle. For a
particle alone the excess is zero up to the time integration's error (the
point-mass bound). For a flow it is the pressure's share: the Ritter front
of a dam break of depth h0 from rest, on a flat bed or a uniform frictionless
incline, runs at 2 sqrt(g h0) beyond free fall, an excess of exactly 2 h0.
Where a mass already moving at V spreads without dropping further (released
with a velocity, or arriving fast on flattening ground), its front gains
about 2 V sqrt(g h) / g over the source head: the shallow-water equations'
own behaviour, not an error. With Coulomb friction the excess measured on
the real DTMs is zero (benchmarks/results/real_terrain.md).

**The energy line.** Coulomb friction tan(phi) times the bed-normal weight
dissipates g tan(phi) per metre travelled along a plane's fall line, where
the horizontal distance is ds cos(theta): a mass that comes to rest has lost
its drop to friction over tan(phi) times its horizontal path. Two travel
angles of the released mass, from the particles' paths sampled at every
step start:

* ``energy_line_deg``: atan(sum V (z0 - z) / sum V L), the volume-weighted
  drop over the volume-weighted horizontal path length L of each particle
  (the mass's energy budget);
* ``centre_of_mass_deg``: the drop of the centre of mass (volume-weighted
  bed elevation) over the horizontal length of its path.

Both need every particle still on the DTM (None otherwise). The centre of
mass's path is shorter than the particles' mean path when the mass spreads,
so its angle is the larger.

:class:`EnergyLine` keeps each particle's source head, start elevation and
path length (carried through removals and splits), the centre of mass's
path, and the largest excess seen, with where and when, so a run's report
shows them and the tests assert them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np
from numba import njit


@njit(cache=True)
def spread_source(src, n_src, offs, nbr, parent, out):
    """out[i] = max(out[i], src[j]) over the neighbours j of row i (CSR offs,
    nbr; a row index j >= n_src is a wall ghost of particle parent[j - n_src])."""
    for i in range(offs.shape[0] - 1):
        m = out[i]
        for jj in range(offs[i], offs[i + 1]):
            j = nbr[jj]
            if j >= n_src:
                j = parent[j - n_src]
            if src[j] > m:
                m = src[j]
        out[i] = m


@dataclass
class Excess:
    """The largest energy excess of a run (m of head) and where it was."""

    head: float = 0.0  # m: v^2/2g + z - source head, the largest over particles and steps (0 if never positive)
    phase: str = ""
    time: float = 0.0  # s
    speed: float = 0.0  # m/s, that particle's speed then
    free_fall_speed: float = 0.0  # m/s, sqrt(2 g (Z* - z)): the bound without the pressure's share

    def as_dict(self) -> dict:
        return {"head_m": self.head, "phase": self.phase, "time_s": self.time, "speed_m_s": self.speed,
                "free_fall_speed_m_s": self.free_fall_speed}


class EnergyLine:
    """Source heads (``start``), start elevations and horizontal path lengths
    per phase; the centre of mass's path; the largest excess over the
    source heads."""

    def __init__(self, g: float, z0: Dict[str, np.ndarray], pos0: Dict[str, np.ndarray],
                 v0: Dict[str, np.ndarray]):
        self.g = float(g)
        self.z0 = {k: np.array(z0[k], dtype=float) for k in z0}
        self.start = {k: self.z0[k] + (v0[k] ** 2).sum(axis=1) / (2.0 * self.g) for k in z0}
        self.last = {k: np.array(pos0[k][:, :2], dtype=float) for k in z0}
        self.path = {k: np.zeros(len(self.z0[k])) for k in z0}
        self.worst = Excess()
        self.removed = False  # some particle left the DTM: no travel angle
        self._com0: Optional[np.ndarray] = None  # (x, y, z) of the centre of mass at the first check
        self._com: Optional[np.ndarray] = None
        self.com_path = 0.0  # m, horizontal length of the centre of mass's path
        self._drop = 0.0  # sum V (z0 - z) and sum V L at the last check
        self._work = 0.0

    def touch(self, contacts) -> None:
        """Spread the source heads one support: ``contacts`` lists, per phase
        k, (other phase, offsets, neighbours, the other phase's ghost parents)
        of its neighbour lists at this step start."""
        old = {k: self.start[k].copy() for k in self.start}
        for k, lists in contacts.items():
            for other, offs, nbr, parent in lists:
                spread_source(old[other], old[other].shape[0], offs, nbr, parent, self.start[k])

    def check(self, t: float, pos: Dict[str, np.ndarray], z: Dict[str, np.ndarray],
              speed: Dict[str, np.ndarray], V: Dict[str, np.ndarray]) -> None:
        """One step start: the particles at map positions ``pos`` (m) on bed
        elevations ``z`` (m) with speeds (m/s) and volumes V, per phase."""
        vz = np.zeros(3)
        vol = drop = work = 0.0
        for k in self.start:
            p = pos[k][:, :2]
            self.path[k] += np.sqrt(((p - self.last[k]) ** 2).sum(axis=1))
            self.last[k] = np.array(p, dtype=float)
            head = speed[k] * speed[k] / (2.0 * self.g) + z[k] - self.start[k]
            if head.size and np.isfinite(head).any():
                i = int(np.nanargmax(head))
                if head[i] > self.worst.head:
                    fall = max(self.start[k][i] - z[k][i], 0.0)  # the drop from its source head
                    self.worst = Excess(float(head[i]), k, float(t), float(speed[k][i]),
                                        float(math.sqrt(2.0 * self.g * fall)))
            vk = V[k]
            vol += float(vk.sum())
            vz += np.array([vk @ p[:, 0], vk @ p[:, 1], vk @ z[k]])
            drop += float(vk @ (self.z0[k] - z[k]))
            work += float(vk @ self.path[k])
        if vol <= 0.0:
            return
        com = vz / vol
        if self._com0 is None:
            self._com0 = com
        else:
            self.com_path += float(math.hypot(*(com[:2] - self._com[:2])))
        self._com = com
        self._drop, self._work = drop / vol, work / vol

    def take(self, k: str, keep: np.ndarray, removal: bool = True) -> None:
        """Keep the rows ``keep`` (a mask or indices) of phase k: particles
        removed (``removal``) or split (daughters repeat their parent's row)."""
        for d in (self.z0, self.start, self.last, self.path):
            d[k] = np.ascontiguousarray(d[k][keep])
        self.removed |= removal

    def shift(self, k: str, dz: np.ndarray) -> None:
        """Move the source heads and start elevations of phase k by ``dz`` (m):
        a split particle's daughters, placed symmetrically about it, start from
        its state on their own bed, one daughter's gain of elevation being the
        other's loss (the engine gives each pair shifts that sum to zero, so
        what a pair gains on a curved bed still counts as excess)."""
        self.start[k] = self.start[k] + dz
        self.z0[k] = self.z0[k] + dz

    def angles(self) -> Dict[str, Optional[float]]:
        """The two travel angles (deg) of the mass so far; None once mass has
        left the DTM or before it has moved."""
        ok = not self.removed and self._com is not None
        e = math.degrees(math.atan2(self._drop, self._work)) if ok and self._work > 0 else None
        c = None
        if ok and self.com_path > 0:
            c = math.degrees(math.atan2(self._com0[2] - self._com[2], self.com_path))
        return {"energy_line_deg": e, "centre_of_mass_deg": c}

    def as_dict(self) -> dict:
        """The report's ``energy`` entry: the excess and the travel angles."""
        return {"excess": self.worst.as_dict(), **self.angles(), "centre_of_mass_path_m": self.com_path,
                "mean_path_m": self._work}
