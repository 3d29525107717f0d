"""Flow diagnostics on particle arrays: fronts, kinetic energy, speeds.

Pure numpy, O(N) and vectorised: the engine calls these every monitor interval
and the reports call them on snapshots, so they must stay cheap.

Conventions (SI units throughout):

* ``position`` is N x d (m), d = 1 or 2, map coordinates; an array of shape (N,)
  is accepted for d = 1.
* ``velocity`` is N x d (m/s), or (N,) for d = 1.
* ``height`` is the height of *one phase* at each particle (m).
* ``volume`` is the particle's constant volume of that phase, m^3 in 2D and
  m^2 (per unit width) in 1D, so that in 1D ``volume / height`` is the width
  dx (m) of the particle's column.
* ``direction`` is the runout direction, a vector of length d (normalised here).
  Front and rear are coordinates *along* it: s = position @ direction (m).
"""

from __future__ import annotations

import math
from typing import Mapping, Optional, Sequence, Tuple

import numpy as np

__all__ = [
    "fronts",
    "kinetic_energy",
    "max_speed",
    "phase_summary",
    "runout_direction",
]


def _as_rows(a: np.ndarray, d: Optional[int] = None) -> np.ndarray:
    """Return ``a`` as a float N x d array (a 1-D array is one column)."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        a = a.reshape(-1, 1)
    if a.ndim != 2 or (d is not None and a.shape[1] != d):
        raise ValueError(f"expected an N x {d or 'd'} array, got shape {a.shape}")
    return a


def _unit(direction: Sequence[float] | np.ndarray | float) -> np.ndarray:
    u = np.atleast_1d(np.asarray(direction, dtype=float)).ravel()
    norm = float(np.sqrt(np.sum(u * u)))
    if u.size not in (1, 2) or not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f"direction must be a non-zero vector of length 1 or 2, got {direction!r}")
    return u / norm


def fronts(
    position: np.ndarray,
    height: np.ndarray,
    volume: np.ndarray,
    direction: Sequence[float] | np.ndarray,
    threshold: float,
) -> Tuple[float, float]:
    """Rear and front of one phase along ``direction`` (m), as a height contour.

    The front is where the phase height falls below ``threshold`` (m), not the
    leading particle. With s = position @ direction (m):

    * 1D: the front lies between the particle of largest s with
      h >= threshold (k) and the next particle beyond it (j, h_j < threshold), at
      the linear interpolation s_k + (h_k - threshold) / (h_k - h_j) (s_j - s_k).
      If no particle lies beyond k, the front is k's column edge
      s_k + dx_k / 2 with dx_k = volume_k / h_k. The rear is the mirror image
      (the crossing going up at the smallest s, or s - dx/2).
    * 2D: the largest (front) and smallest (rear) s over the particles with
      h >= threshold.

    Returns ``(rear, front)`` in m along ``direction``; ``(nan, nan)`` when no
    particle reaches ``threshold`` (including empty arrays). Cost O(N), no sort.
    """
    u = _unit(direction)
    d = u.size
    h = np.asarray(height, dtype=float).ravel()
    if h.size == 0:
        return math.nan, math.nan
    s = _as_rows(position, d) @ u
    if s.shape[0] != h.size:
        raise ValueError(f"position has {s.shape[0]} rows but height has {h.size}")
    wet = h >= threshold
    if not np.any(wet):
        return math.nan, math.nan
    k_front = int(np.argmax(np.where(wet, s, -np.inf)))
    k_rear = int(np.argmin(np.where(wet, s, np.inf)))
    if d == 2:
        return float(s[k_rear]), float(s[k_front])

    v = np.asarray(volume, dtype=float).ravel()
    if v.size != h.size:
        raise ValueError(f"volume has {v.size} entries but height has {h.size}")
    return (
        _crossing(s, h, v, k_rear, threshold, sign=-1.0),
        _crossing(s, h, v, k_front, threshold, sign=+1.0),
    )


def _crossing(s, h, v, k, threshold, sign):
    """1D contour beyond particle k in the sense ``sign`` (+1 front, -1 rear).

    Every particle beyond s_k in that sense has h < threshold by the choice of k;
    the nearest of them is the interpolation partner."""
    ahead = sign * (s - s[k])
    dist = np.where(ahead > 0.0, ahead, np.inf)
    j = int(np.argmin(dist))
    if not np.isfinite(dist[j]):  # nothing beyond k: its column edge
        return float(s[k] + sign * 0.5 * v[k] / h[k])
    w = (h[k] - threshold) / (h[k] - h[j])  # in [0, 1]: h_k >= threshold > h_j
    return float(s[k] + w * (s[j] - s[k]))


def kinetic_energy(velocity: np.ndarray, volume: np.ndarray, density: float) -> float:
    """Kinetic energy sum 0.5 rho V |v|^2 of one phase.

    ``velocity`` N x d (m/s), ``volume`` N (m^3 in 2D, m^2 in 1D), ``density``
    rho (kg/m^3). Returns J in 2D, J/m (per unit width) in 1D; 0 for N = 0."""
    vel = _as_rows(velocity)
    vol = np.asarray(volume, dtype=float).ravel()
    if vol.size != vel.shape[0]:
        raise ValueError(f"velocity has {vel.shape[0]} rows but volume has {vol.size}")
    return float(0.5 * density * np.dot(vol, np.einsum("ij,ij->i", vel, vel)))


def max_speed(velocity: np.ndarray) -> float:
    """Largest particle speed max |v| (m/s); 0 for N = 0."""
    vel = _as_rows(velocity)
    if vel.shape[0] == 0:
        return 0.0
    return float(np.sqrt(np.max(np.einsum("ij,ij->i", vel, vel))))


def phase_summary(
    fields: Mapping[str, np.ndarray],
    density: float,
    direction: Sequence[float] | np.ndarray,
    threshold: float,
) -> dict:
    """The per-phase entries of a :class:`~debrisflow.records.MonitorRow`.

    ``fields`` holds at least 'position', 'velocity', 'height', 'volume' of one
    phase (see :data:`debrisflow.records.SNAPSHOT_FIELDS`). Returns floats:
    'front', 'rear' (m along ``direction``), 'max_speed' (m/s), 'volume'
    (m^3 or m^2, the summed particle volume), 'kinetic_energy' (J or J/m)."""
    rear, front = fronts(fields["position"], fields["height"], fields["volume"], direction, threshold)
    return {
        "front": front,
        "rear": rear,
        "max_speed": max_speed(fields["velocity"]),
        "volume": float(np.sum(np.asarray(fields["volume"], dtype=float))),
        "kinetic_energy": kinetic_energy(fields["velocity"], fields["volume"], density),
    }


def runout_direction(
    dimension: int,
    explicit: Optional[Sequence[float]] = None,
    bed_type: str = "horizontal",
    bed_direction_deg: float = 0.0,
) -> np.ndarray:
    """The unit vector (length ``dimension``) along which fronts and runout are measured.

    ``explicit`` (output.runout_direction) wins and is normalised. Otherwise +x,
    or on an inclined plane the downslope vector (cos a, sin a) with
    a = ``bed_direction_deg`` in 2D, (sign cos a) in 1D."""
    if dimension not in (1, 2):
        raise ValueError(f"dimension must be 1 or 2, got {dimension!r}")
    if explicit is not None:
        u = _unit(explicit)
        if u.size != dimension:
            raise ValueError(f"runout_direction needs {dimension} component(s), got {u.size}")
        return u
    if bed_type == "inclined_plane":
        a = math.radians(bed_direction_deg)
        if dimension == 1:
            return np.array([1.0 if math.cos(a) >= 0.0 else -1.0])
        return np.array([math.cos(a), math.sin(a)])
    return np.array([1.0]) if dimension == 1 else np.array([1.0, 0.0])
