"""What the engine's state reads as, without changing it: the snapshot
and the monitor row the observers get, the particles' speeds along the bed,
the kinetic energy, and the per-phase arrays of the grid outputs and
erosion. A base of :class:`debrisflow.engine.Engine`, whose state (``s``,
``names``, ``pos``, ``vel``, ``V``, ``l``, ``rho``, ``t``, ``step``,
``metric``, ``vertical``, ``terrain``, ``asleep``) it reads."""

from __future__ import annotations

from typing import TYPE_CHECKING, Dict, Optional

import numpy as np

from . import diagnostics as diag
from .numerics.surface import surface_speed, zero_non_finite
from .records import MonitorRow, Snapshot

if TYPE_CHECKING:
    from .engine import Geometry


class EngineViews:
    """The read-only views of an Engine's state (module text)."""

    def snapshot(self, ev) -> Snapshot:
        """The state at t for the observers: per phase map positions and velocities, heights and flow
        depth normal to the bed, porosity, volume, smoothing length (and elevation and speed on a DTM)."""
        s = self.s
        d = s.dim
        phases = {}
        for k in self.names:
            e = ev[k]
            h_tot = e.h + e.h_oth
            own_w = e.h if k == "fluid" else e.h_oth
            por = np.divide(own_w, h_tot, out=np.zeros_like(h_tot), where=h_tot > 0)
            cos = e.geo.cos  # on a DTM: summation heights are vertical, reported normal to the bed
            phases[k] = {
                "position": s.to_map(self.pos[k])[:, :d].copy(),
                "velocity": self._map_vel(self.vel[k])[:, :d].copy(),
                "height": e.h * cos,
                "flow_depth": h_tot * cos,
                "porosity": por,
                "volume": self.V[k].copy(),
                "smoothing_length": self.l[k].copy(),
            }
            if s.slope_angle != 0.0:
                phases[k]["surface_position"] = self.pos[k][:, :d].copy()
            if self.metric:
                phases[k]["elevation"] = e.geo.z.copy()
                phases[k]["speed"] = self.speed(k)
        return Snapshot(self.t, phases)

    def _map_vel(self, v):
        """Velocities in the map frame: on a plane, the downslope part times cos(theta)."""
        if self.s.slope_angle == 0.0:
            return v
        return self.s.to_map(v)

    def speed(self, k: str, geo: Optional[Geometry] = None) -> np.ndarray:
        """Speed of the particles of phase k along the bed surface (m/s)."""
        v = self.vel[k]
        if not self.metric or self.vertical:
            return np.sqrt((v * v).sum(axis=1))
        if geo is None:
            b = self.terrain.sample(self.pos[k][:, 0], self.pos[k][:, 1])
            zx, zy = b["zx"], b["zy"]  # fresh arrays: zeroed in place where the DTM has no slope
            zero_non_finite((zx, zy))
        else:
            zx, zy = geo.slope[:, 0].copy(), geo.slope[:, 1].copy()
        out = np.empty(v.shape[0])
        surface_speed(v, zx, zy, v.shape[0], out)
        return out

    def max_speed(self, ev=None, min_height: float = 0.0) -> float:
        """Largest particle speed (m/s); with ``min_height`` > 0 (and the
        evaluation ``ev`` of the current state) over the particles whose
        height is at least that (m)."""
        out = 0.0
        for k in self.names:
            sp = self.speed(k, ev[k].geo if ev is not None else None)
            if min_height > 0.0 and ev is not None:
                sp = sp[ev[k].h * ev[k].geo.cos >= min_height]
            out = max(out, float(sp.max(initial=0.0)))
        return out

    def kinetic_energy(self) -> float:
        if self.metric:
            return sum(0.5 * self.rho[k] * float((self.V[k] * self.speed(k) ** 2).sum()) for k in self.names)
        return sum(diag.kinetic_energy(self.vel[k], self.V[k], self.rho[k]) for k in self.names)

    def grid_phases(self, velocities: bool = False) -> Dict[str, dict]:
        """Per phase x, y, V, l, speed (and vx, vy) for the grid outputs and
        erosion (numerics/gridding.py); V is the engine's own array (erosion
        updates it in place)."""
        out = {}
        for k in self.names:
            d = {"x": np.ascontiguousarray(self.pos[k][:, 0]), "y": np.ascontiguousarray(self.pos[k][:, 1]),
                 "V": self.V[k], "l": self.l[k], "speed": self.speed(k)}
            if velocities:
                d["vx"] = np.ascontiguousarray(self.vel[k][:, 0])
                d["vy"] = np.ascontiguousarray(self.vel[k][:, 1])
            out[k] = d
        return out

    def monitor(self, ev, dt) -> MonitorRow:
        s = self.s
        ph = {}
        for k in self.names:
            e = ev[k]
            mp = s.to_map(self.pos[k])[:, : s.dim]
            if self.metric:  # distance travelled from the highest release point, horizontally
                dist = np.hypot(mp[:, 0] - s.release_top[0], mp[:, 1] - s.release_top[1])
                wet = e.h * e.geo.cos >= s.front_threshold
                rear, front = ((float(dist[wet].min()), float(dist[wet].max())) if wet.any()
                               else (float("nan"), float("nan")))
                sp = self.speed(k, e.geo)
                ph[k] = {"front": front, "rear": rear, "max_speed": float(sp.max(initial=0.0)),
                         "volume": float(self.V[k].sum()),
                         "kinetic_energy": 0.5 * self.rho[k] * float((self.V[k] * sp * sp).sum()),
                         "asleep": float(self.asleep[k].sum())}
                continue
            rear, front = diag.fronts(mp, e.h, self.V[k], s.runout_direction[: s.dim], s.front_threshold)
            ph[k] = {"front": front, "rear": rear, "max_speed": diag.max_speed(self.vel[k]),
                     "volume": float(self.V[k].sum()),
                     "kinetic_energy": diag.kinetic_energy(self.vel[k], self.V[k], self.rho[k]),
                     "asleep": float(self.asleep[k].sum())}
        return MonitorRow(self.t, dt, self.step, self.kinetic_energy(), ph)
