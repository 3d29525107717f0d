"""Generated terrains for the shipped cases and the checks (MODEL.md V7, V8).

Each generator returns a :class:`~debrisflow.terrain.Terrain` built by
``terrain.generated`` on cells of ``cell_size`` (m) in a projected CRS in metres
(EPSG:32632 by default; the coordinates are local, near the origin), with its
geometry in its docstring. All flows fall towards +x; x and y are horizontal
map coordinates, Z the elevation (m).

- ``GENERATORS``: name -> generator, ``build(name, cell_size, **params)`` with a
  clear error for an unknown name or parameter (the case's ``bed.generated``).
- ``RELEASES``: name -> the suggested initial mass of the shipped case, a
  :class:`Release` (a polygon in map coordinates and a uniform bed-normal
  thickness); ``release(name, **params)`` takes the generator's parameters.
- ``WALLS``: name -> the reflecting polyline walls a DTM cannot represent
  (the USGS flume's side walls and hopper back wall); ``walls(name, **params)``.

Volumes: a thickness h measured normal to the bed over a bed of surface area
A_s holds V = h A_s, with A_s = integral of sqrt(1 + |grad Z|^2) over the
polygon's plan area (= plan area / cos(theta) on a plane).
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional

import numpy as np

from debrisflow.terrain import LOCAL_CRS, Terrain, TerrainError, generated

#: Largest generated grid (cells); a finer cell size is an error, not a swap storm.
MAX_CELLS = 20_000_000
_P = "bed.generated.parameters"


@dataclass(frozen=True)
class Release:
    """A suggested initial mass: ``vertices`` (k, 2) of a polygon in map
    coordinates (m, counter-clockwise) filled with a uniform ``thickness``
    measured normal to the bed (m); ``volume`` = thickness x bed surface area
    (m3), ``plan_area`` the polygon's horizontal area (m2)."""

    vertices: np.ndarray
    thickness: float
    volume: float
    plan_area: float
    porosity: Optional[float] = None
    info: Dict[str, float] = field(default_factory=dict)

    def as_case(self) -> dict:
        """The ``initial[]`` entry of a case file (needs ``porosity``)."""
        d = {"region": {"shape": "polygon", "vertices": [[round(float(x), 4), round(float(y), 4)]
                                                         for x, y in self.vertices]},
             "height": round(self.thickness, 6), "thickness_measured": "bed_normal"}
        if self.porosity is not None:
            d["porosity"] = self.porosity
        return d


# ------------------------------------------------------------------ helpers
def _bad(param: str, value, allowed: str) -> TerrainError:
    return TerrainError(f"{_P}.{param}: {value!r} is not allowed; {allowed}")


def _positive(**kw):
    for k, v in kw.items():
        if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
            raise _bad(k, v, "a number > 0 is required")


def _angle(name, v, lo=0.0, hi=90.0):
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and lo < v < hi):
        raise _bad(name, v, f"an angle {lo:g} < {name} < {hi:g} (deg) is required")


def _grid(func, x_min, x_max, y_min, y_max, cell_size, crs) -> Terrain:
    """Cells whose edges fall on multiples of cell_size, covering the box."""
    _positive(cell_size=cell_size)
    dx = float(cell_size)
    xe0, xe1 = math.floor(x_min / dx + 1e-9) * dx, math.ceil(x_max / dx - 1e-9) * dx
    ye0, ye1 = math.floor(y_min / dx + 1e-9) * dx, math.ceil(y_max / dx - 1e-9) * dx
    _cells(round((xe1 - xe0) / dx) * round((ye1 - ye0) / dx), cell_size)
    return generated(func, (xe0 + dx / 2, xe1 - dx / 2), (ye0 + dx / 2, ye1 - dx / 2), dx, crs)


def _cells(n, cell_size):
    if n > MAX_CELLS:
        raise TerrainError(f"bed.generated.cell_size: {cell_size!r} gives {n:,} cells; at most {MAX_CELLS:,} "
                           "are allowed (use a coarser cell size)")


def _rectangle(x0, x1, y0, y1) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def _surface_area(grad, x0, x1, y0, y1, n=48) -> float:
    """Integral of sqrt(1 + Z_x^2 + Z_y^2) over a rectangle (Gauss-Legendre n x n)."""
    t, w = np.polynomial.legendre.leggauss(n)
    xs = 0.5 * (x1 - x0) * t + 0.5 * (x1 + x0)
    ys = 0.5 * (y1 - y0) * t + 0.5 * (y1 + y0)
    X, Y = np.meshgrid(xs, ys)
    zx, zy = grad(X, Y)
    return float(w @ np.sqrt(1 + zx**2 + zy**2) @ w) * 0.25 * (x1 - x0) * (y1 - y0)


def _step(u):
    """S(u) = (1 + tanh u) / 2, a smooth step from 0 to 1."""
    return 0.5 * (1.0 + np.tanh(u))


def _dstep(u):
    """S'(u) = (1 - tanh^2 u) / 2."""
    return 0.5 * (1.0 - np.tanh(u) ** 2)


def _step_integral(x, a, w):
    """Integral from -inf of S((s - a)/w) ds = ((x - a) + w log(2 cosh((x - a)/w))) / 2."""
    u = (x - a) / w
    return 0.5 * ((x - a) + w * np.logaddexp(u, -u))


# ------------------------------------------------------------------ plane
def plane(cell_size: float = 1.0, angle_deg: float = 30.0, length: float = 100.0, width: float = 50.0,
          crs: str = LOCAL_CRS) -> Terrain:
    """A plane of angle theta = ``angle_deg`` falling towards +x:
    Z = (length - x) tan(theta) for 0 <= x <= length (horizontal, m),
    -width/2 <= y <= width/2; Z = 0 along its foot x = length."""
    _angle("angle_deg", angle_deg)
    _positive(length=length, width=width)
    t = math.tan(math.radians(angle_deg))
    return _grid(lambda X, Y: (length - X) * t, 0.0, length, -width / 2, width / 2, cell_size, crs)


# ------------------------------------------------------------------ plane to flat (V8)
@dataclass(frozen=True)
class _PlaneToFlat:
    angle_deg: float
    slope_length: float
    flat_length: float
    width: float
    transition_radius: float

    def __post_init__(self):
        _angle("angle_deg", self.angle_deg)
        _positive(slope_length=self.slope_length, flat_length=self.flat_length, width=self.width)
        if not (isinstance(self.transition_radius, (int, float)) and self.transition_radius >= 0):
            raise _bad("transition_radius", self.transition_radius, "a radius >= 0 (m) is required")
        a = self.tangent_length
        if a >= 0.8 * self.slope_length or a >= self.flat_length:
            raise _bad("transition_radius", self.transition_radius,
                       f"its tangent length R tan(theta/2) = {a:.3g} m must be < 0.8 slope_length and < flat_length")

    @property
    def theta(self):
        return math.radians(self.angle_deg)

    @property
    def tangent_length(self):
        return self.transition_radius * math.tan(self.theta / 2)

    @property
    def x_top(self):
        return -self.slope_length * math.cos(self.theta)

    def z(self, X, Y=None):
        t, R, a = math.tan(self.theta), self.transition_radius, self.tangent_length
        X = np.asarray(X, dtype=np.float64)
        z = np.where(X < 0, -t * X, 0.0)
        if R > 0:
            x1 = -a * math.cos(self.theta)
            arc = (X > x1) & (X < a)
            z = np.where(arc, R - np.sqrt(np.maximum(R * R - (X - a) ** 2, 0.0)), z)
        return z


def plane_to_flat(cell_size: float = 1.0, angle_deg: float = 30.0, slope_length: float = 100.0,
                  flat_length: float = 100.0, width: float = 40.0, transition_radius: float = 0.0,
                  crs: str = LOCAL_CRS) -> Terrain:
    """A plane of angle theta falling towards +x onto a horizontal runout (V8).

    The plane Z = -x tan(theta) runs ``slope_length`` along the slope (m), from
    x = -slope_length cos(theta) (Z = H = slope_length sin(theta)) down to the
    kink at x = 0; the flat Z = 0 runs from x = 0 to ``flat_length``;
    -width/2 <= y <= width/2. ``transition_radius`` R = 0: a sharp kink; R > 0:
    a circular arc of radius R tangent to both, Z = R - sqrt(R^2 - (x - a)^2)
    for -a cos(theta) < x < a, a = R tan(theta/2) (it cuts the corner; C1,
    curvature 1/R on the arc). Energy line (V8, Coulomb mu = tan(delta),
    curvature term off): a point mass from (x_c, Z_c) stops at
    x = x_c + Z_c / mu whatever R (the friction work is mu g times the
    horizontal distance on any profile)."""
    g = _PlaneToFlat(angle_deg, slope_length, flat_length, width, transition_radius)
    return _grid(g.z, g.x_top, flat_length, -width / 2, width / 2, cell_size, crs)


def plane_to_flat_release(thickness: float = 1.0, **params) -> Release:
    """A rectangle on the plane from 10 % to 20 % of the slope length below its
    top, across the middle fifth of the width, ``thickness`` m thick (bed
    normal). ``info``: x_c, z_c of the bed under its centroid and
    ``stop_x_per_mu`` = z_c: the V8 stop is x_c + z_c / mu."""
    g = _PlaneToFlat(**_bind("plane_to_flat", params))
    _positive(thickness=thickness)
    c = math.cos(g.theta)
    x0, x1 = g.x_top + 0.1 * g.slope_length * c, g.x_top + 0.2 * g.slope_length * c
    y = 0.1 * g.width
    plan = (x1 - x0) * 2 * y
    xc = 0.5 * (x0 + x1)
    zc = float(g.z(xc))
    return Release(_rectangle(x0, x1, -y, y), float(thickness), thickness * plan / c, plan,
                   info={"x_c": xc, "z_c": zc, "stop_x_per_mu": zc})


# ------------------------------------------------------------------ lake over a bump (V7)
def bump_lake(cell_size: float = 0.1, length: float = 25.0, width: float = 10.0, centre_x: float = 10.0,
              centre_y: float = 0.0, amplitude: float = 0.2, coefficient: float = 0.05,
              crs: str = LOCAL_CRS) -> Terrain:
    """V7 in 2D: a radial bump in a flat box,
    Z = max(0, amplitude - coefficient r^2), r the horizontal distance from
    (centre_x, centre_y): by default Z = max(0, 0.2 - 0.05 r^2), a bump 0.2 m
    high and 2 m in radius (slope 0.1 r, at most 0.2 at its rim, where Z has
    a kink as in V7) at (10, 0) in the box 0 <= x <= 25, -5 <= y <= 5 (m).
    Cell centres lie on multiples of cell_size from x = 0, y = -width/2, so
    with a cell size dividing 10 and 5 the bump's top is a cell centre.
    The lake: water of free surface 0.5 m, depth 0.5 - Z (:func:`bump_lake_water`)."""
    _positive(length=length, width=width, amplitude=amplitude, coefficient=coefficient, cell_size=cell_size)
    _cells((round(length / cell_size) + 1) * (round(width / cell_size) + 1), cell_size)

    def z(X, Y):
        return np.maximum(0.0, amplitude - coefficient * ((X - centre_x) ** 2 + (Y - centre_y) ** 2))

    return generated(z, (0.0, length), (-width / 2, width / 2), cell_size, crs)


def smooth_bump(cell_size: float = 0.1, length: float = 25.0, width: float = 10.0, centre_x: float = 10.0,
                centre_y: float = 0.0, amplitude: float = 0.2, radius: float = 1.5,
                crs: str = LOCAL_CRS) -> Terrain:
    """A smooth (C-infinity) radial bump in a flat box, for the lake at rest
    over a DTM: Z = amplitude exp(-r^2 / radius^2), r from (centre_x,
    centre_y), in 0 <= x <= length, -width/2 <= y <= width/2 (m). By default
    0.2 m high, slope at most 0.2 / radius sqrt(2/e) = 0.11. Unlike
    :func:`bump_lake` (MODEL.md V7's max(0, ...) bump, with a slope break at
    its rim), its slopes vary smoothly at every scale, so SPH summation heights
    can follow the lake's depth exactly (cases/verification/v7_lake_over_bump.yaml)."""
    _positive(length=length, width=width, amplitude=amplitude, radius=radius, cell_size=cell_size)
    _cells((round(length / cell_size) + 1) * (round(width / cell_size) + 1), cell_size)

    def z(X, Y):
        return amplitude * np.exp(-((X - centre_x) ** 2 + (Y - centre_y) ** 2) / radius**2)

    return generated(z, (0.0, length), (-width / 2, width / 2), cell_size, crs)


def bump_lake_water(terrain: Terrain, surface: float = 0.5, measured: str = "vertical") -> np.ndarray:
    """Water depth of a lake at rest of free surface ``surface`` (m) on the
    terrain's grid: vertical depth max(0, surface - Z), or bed-normal
    (``measured="bed_normal"``) max(0, surface - Z) cos(theta)."""
    h = np.maximum(0.0, surface - terrain.z)
    if measured == "bed_normal":
        return h / np.sqrt(1 + terrain.zx**2 + terrain.zy**2)
    if measured != "vertical":
        raise TerrainError(f"measured: {measured!r} is not allowed; vertical or bed_normal")
    return h


# ------------------------------------------------------------------ USGS flume
#: Material of the USGS flume experiments (Iverson et al. 2010): grain and
#: pore-fluid (water + fines) densities (kg/m3), solid volume fraction (-).
USGS_FLUME_MATERIAL = {"rho_s": 2700.0, "rho_w": 1100.0, "solid_fraction": 0.62, "porosity": 0.38}


@dataclass(frozen=True)
class _UsgsFlume:
    slope_deg: float
    chute_length: float
    transition_radius: float
    pad_slope_deg: float
    pad_length: float
    pad_width: float
    channel_width: float
    hopper_length: float
    hopper_volume: float
    margin: float

    def __post_init__(self):
        _angle("slope_deg", self.slope_deg)
        _angle("pad_slope_deg", self.pad_slope_deg, 0.0, self.slope_deg)
        _positive(chute_length=self.chute_length, transition_radius=self.transition_radius,
                  pad_length=self.pad_length, pad_width=self.pad_width, channel_width=self.channel_width,
                  hopper_length=self.hopper_length, hopper_volume=self.hopper_volume, margin=self.margin)
        if self.pad_width <= self.channel_width:
            raise _bad("pad_width", self.pad_width, f"must exceed channel_width ({self.channel_width})")

    @property
    def t1(self):
        return math.radians(self.slope_deg)

    @property
    def t2(self):
        return math.radians(self.pad_slope_deg)

    @property
    def x_back(self):
        """x of the hopper's back wall (the gate is at x = 0)."""
        return -self.hopper_length * math.cos(self.t1)

    @property
    def x_arc(self):
        """x where the transition arc starts (end of the 31 deg chute)."""
        return self.chute_length * math.cos(self.t1)

    @property
    def x_centre(self):
        return self.x_arc + self.transition_radius * math.sin(self.t1)

    @property
    def x_pad(self):
        """x where the arc meets the pad: the channel's mouth (Z = 0)."""
        return self.x_centre - self.transition_radius * math.sin(self.t2)

    def z(self, X, Y=None):
        R, t1, t2 = self.transition_radius, self.t1, self.t2
        X = np.asarray(X, dtype=np.float64)
        z_arc_start = R * (math.cos(t2) - math.cos(t1))
        zc = R * math.cos(t2)
        chute = z_arc_start + math.tan(t1) * (self.x_arc - X)
        arc = zc - np.sqrt(np.maximum(R * R - (X - self.x_centre) ** 2, 0.0))
        pad = -math.tan(t2) * (X - self.x_pad)
        return np.where(X <= self.x_arc, chute, np.where(X < self.x_pad, arc, pad))


def usgs_flume(cell_size: float = 0.25, slope_deg: float = 31.0, chute_length: float = 78.0,
               transition_radius: float = 10.0, pad_slope_deg: float = 2.5, pad_length: float = 40.0,
               pad_width: float = 30.0, channel_width: float = 2.0, hopper_length: float = 4.7,
               hopper_volume: float = 10.0, margin: float = 2.0, crs: str = LOCAL_CRS) -> Terrain:
    """The USGS debris-flow flume (H.J. Andrews Forest, Oregon) from its
    published geometry (Iverson, Costa & LaHusen 1992, USGS OFR 92-483;
    Iverson et al. 2010, JGR 115, F03005): a rectangular concrete chute 2 m wide
    at 31 deg, a smooth transition to a runout pad of about 2.5 deg.

    Coordinates: the headgate at x = 0 on the channel's centreline y = 0; x
    horizontal, downstream. The bed is 31 deg (``slope_deg``) from the hopper
    (``hopper_length`` = 4.7 m along the bed behind the gate, back wall at
    x = -4.7 cos 31 = -4.03 m) down ``chute_length`` = 78 m along the bed from
    the gate (to x = 66.86 m), then a circular arc of radius
    ``transition_radius`` = 10 m tangent to both slopes, to the pad at
    x_pad = 71.57 m, Z = 0; the pad falls at ``pad_slope_deg`` = 2.5 deg for
    ``pad_length`` = 40 m (horizontal). Z depends on x only: the grid spans
    -pad_width/2 <= y <= pad_width/2 (30 m) over its whole length, and
    ``margin`` = 2 m of the 31 deg plane behind the back wall (room for the
    walls' mirror particles). Gate at Z = 41.59 m, chute drop 40.17 m.

    The side walls and the back wall are not in the DTM: they are the polyline
    of :func:`usgs_flume_walls`; the hopper's contents are
    :func:`usgs_flume_release`; the material is ``USGS_FLUME_MATERIAL``."""
    g = _UsgsFlume(slope_deg, chute_length, transition_radius, pad_slope_deg, pad_length, pad_width,
                   channel_width, hopper_length, hopper_volume, margin)
    return _grid(g.z, g.x_back - margin, g.x_pad + pad_length, -pad_width / 2, pad_width / 2, cell_size, crs)


def usgs_flume_walls(**params) -> List[np.ndarray]:
    """One open polyline (map coordinates, m), U-shaped with right-angled
    corners: the right side wall y = -w/2 from the channel's mouth x_pad up
    to the back wall, the hopper's back wall x = x_back across the channel, and
    the left side wall y = +w/2 back down to x_pad (w = channel_width). The
    channel opens onto the pad at x_pad; the gate (x = 0) is open at t = 0."""
    g = _UsgsFlume(**_bind("usgs_flume", params))
    w = 0.5 * g.channel_width
    return [np.array([[g.x_pad, -w], [g.x_back, -w], [g.x_back, w], [g.x_pad, w]])]


def usgs_flume_release(**params) -> Release:
    """The hopper's contents at the moment the gate opens: a uniform layer
    between the back wall and the gate (x_back <= x <= 0, |y| <= w/2), of
    bed-normal thickness hopper_volume / (hopper_length w) = 10 / 9.4 = 1.064 m
    (volume 10 m3), porosity 0.38 (solid fraction 0.62). The real hopper holds
    a wedge (gate perpendicular to the bed, free surface about horizontal),
    deepest at the gate; the uniform layer keeps the volume, with its centroid
    at mid-hopper (Z = 42.80 m), somewhat upslope of the wedge's."""
    g = _UsgsFlume(**_bind("usgs_flume", params))
    w = 0.5 * g.channel_width
    h = g.hopper_volume / (g.hopper_length * g.channel_width)
    plan = -g.x_back * g.channel_width
    return Release(_rectangle(g.x_back, 0.0, -w, w), h, g.hopper_volume, plan,
                   porosity=USGS_FLUME_MATERIAL["porosity"],
                   info={"z_gate": float(g.z(0.0)), "x_pad": g.x_pad, "x_arc": g.x_arc,
                         "z_centroid": float(g.z(0.5 * g.x_back))})


# ------------------------------------------------------------------ Sham Tseng-like hillslope
_CHANNEL_GROWTH = 10.0  # m, width of the smooth step over which the channel deepens
_CHANNEL_FADE = 20.0  # m, ... and over which it fades out on the fan


@dataclass(frozen=True)
class _ShamTseng:
    source_slope_deg: float
    channel_slope_deg: float
    fan_slope_deg: float
    source_end: float
    source_transition: float
    fan_start: float
    fan_transition: float
    channel_depth: float
    channel_half_width: float
    channel_start: float
    channel_end: float
    length: float
    width: float

    def __post_init__(self):
        _angle("source_slope_deg", self.source_slope_deg)
        _angle("channel_slope_deg", self.channel_slope_deg, 0.0, self.source_slope_deg)
        _angle("fan_slope_deg", self.fan_slope_deg, 0.0, self.channel_slope_deg)
        _positive(source_end=self.source_end, source_transition=self.source_transition,
                  fan_transition=self.fan_transition, channel_half_width=self.channel_half_width,
                  length=self.length, width=self.width)
        if not self.channel_depth >= 0:
            raise _bad("channel_depth", self.channel_depth, "a depth >= 0 (m) is required")
        if not self.source_end < self.fan_start < self.length - 2 * self.fan_transition:
            raise _bad("fan_start", self.fan_start, f"source_end < fan_start < length - 2 fan_transition "
                       f"({self.source_end} .. {self.length - 2 * self.fan_transition})")
        if not self.channel_start < self.channel_end < self.length:
            raise _bad("channel_end", self.channel_end, f"channel_start ({self.channel_start}) < channel_end < length")
        if self.width < 4 * self.channel_half_width:
            raise _bad("width", self.width, f"at least 4 channel_half_width ({4 * self.channel_half_width})")

    def _tans(self):
        return tuple(math.tan(math.radians(a)) for a in
                     (self.source_slope_deg, self.channel_slope_deg, self.fan_slope_deg))

    def _f(self, x):
        s1, s2, s3 = self._tans()
        return (s1 * x + (s2 - s1) * _step_integral(x, self.source_end, self.source_transition)
                + (s3 - s2) * _step_integral(x, self.fan_start, self.fan_transition))

    def thalweg(self, x):
        """Z(x, 0): the thalweg, 0 at x = length."""
        return self._f(self.length) - self._f(np.asarray(x, dtype=np.float64))

    def thalweg_slope(self, x):
        """-dZ/dx along the thalweg (tan of the slope angle)."""
        s1, s2, s3 = self._tans()
        return (s1 + (s2 - s1) * _step((x - self.source_end) / self.source_transition)
                + (s3 - s2) * _step((x - self.fan_start) / self.fan_transition))

    def depth(self, x):
        ua = (x - self.channel_start) / _CHANNEL_GROWTH
        ub = (x - self.channel_end) / _CHANNEL_FADE
        return self.channel_depth * _step(ua) * (1 - _step(ub)), ua, ub

    def z(self, X, Y):
        D, _, _ = self.depth(X)
        u2 = np.minimum((Y / self.channel_half_width) ** 2, 1.0)
        return self.thalweg(X) + D * (1 - (1 - u2) ** 3)

    def gradient(self, X, Y):
        """(Z_x, Z_y), analytic."""
        D, ua, ub = self.depth(X)
        dD = self.channel_depth * (_dstep(ua) / _CHANNEL_GROWTH * (1 - _step(ub))
                                   - _step(ua) * _dstep(ub) / _CHANNEL_FADE)
        u = Y / self.channel_half_width
        inside = np.abs(u) < 1
        c = np.where(inside, (1 - u * u) ** 3, 0.0)
        dc = np.where(inside, -6 * u * (1 - u * u) ** 2, 0.0)
        return -self.thalweg_slope(X) + dD * (1 - c), -D * dc / self.channel_half_width

    def reach(self, alpha_deg: float, x_start: float) -> float:
        """Horizontal x where the line falling at alpha from the thalweg at
        x_start meets the thalweg again (the energy-line runout); inf when it
        is still above the terrain at x = length."""
        t = math.tan(math.radians(alpha_deg))
        z0 = float(self.thalweg(x_start))

        def g(x):  # height of the energy line above the thalweg
            return z0 - t * (x - x_start) - float(self.thalweg(x))

        if g(self.length) > 0:
            return math.inf
        lo = x_start + 1e-6
        while g(lo) <= 0 and lo < self.length:  # start where the terrain is steeper than alpha
            lo += 1.0
        hi = self.length
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if g(mid) > 0 else (lo, mid)
        return 0.5 * (lo + hi)


def sham_tseng_like(cell_size: float = 2.0, source_slope_deg: float = 38.0, channel_slope_deg: float = 27.0,
                    fan_slope_deg: float = 4.0, source_end: float = 55.0, source_transition: float = 8.0,
                    fan_start: float = 350.0, fan_transition: float = 25.0, channel_depth: float = 3.0,
                    channel_half_width: float = 12.0, channel_start: float = 60.0, channel_end: float = 380.0,
                    length: float = 650.0, width: float = 240.0, crs: str = LOCAL_CRS) -> Terrain:
    """A channelled hillslope ending on a fan, inspired by the 1999 Sham Tseng
    San Tsuen debris flow (Hong Kong; about 600 m3 released, travel angle
    about 24 deg). Not a survey of the site. C2 everywhere, C-infinity along x.

    Domain 0 <= x <= ``length`` (650 m, horizontal, downslope), |y| <= width/2
    (120 m). Thalweg Z_t(x) with slope tan(beta(x)) = s1 + (s2 - s1) S((x - a1)/w1)
    + (s3 - s2) S((x - a2)/w2), S(u) = (1 + tanh u)/2, integrated in closed form
    (Z_t = 0 at x = length): s1 = tan 38 deg on the source slope (x < a1 =
    ``source_end`` = 55 m, over w1 = 8 m) to s2 = tan 27 deg in the channel, to
    s3 = tan 4 deg on the fan (a2 = ``fan_start`` = 350 m, w2 = 25 m: the slope
    is below 8 deg from x = 371 m). Drop: 181 m from x = 20 m to the fan apex
    (x = 400 m), 214 m over the whole domain.
    Cross-section: a channel cut into the otherwise planar hillslope,
    Z = Z_t(x) + D(x) (1 - (1 - (y/b)^2)^3) for |y| < b = ``channel_half_width``
    (12 m), Z_t + D beyond: depth D(x) = ``channel_depth`` (3 m)
    S((x - 60)/10) (1 - S((x - 380)/20)), so the source slope above x ~ 40 m
    is planar (D < 0.06 m), the channel is 3 m deep from x ~ 80 m (bank slopes
    up to 23 deg, Z_yy = 6 D / b^2 = 0.125 1/m at the thalweg), and it fades
    out on the fan from x ~ 360 m; the fan is then an open 4 deg plane where the
    flow can spread. The release: :func:`sham_tseng_release`."""
    g = _ShamTseng(source_slope_deg, channel_slope_deg, fan_slope_deg, source_end, source_transition, fan_start,
                   fan_transition, channel_depth, channel_half_width, channel_start, channel_end, length, width)
    return _grid(g.z, 0.0, length, -width / 2, width / 2, cell_size, crs)


def sham_tseng_release(volume: float = 600.0, x_min: float = 20.0, x_max: float = 40.0,
                       half_width: float = 8.0, **params) -> Release:
    """The source of the shipped case: the rectangle x_min <= x <= x_max,
    |y| <= half_width (20 m x 16 m = 320 m2 plan) on the 38 deg source slope
    just above the channel head, filled with a uniform bed-normal thickness
    h = volume / A_s (A_s the bed's surface area over it, Gauss-Legendre
    48 x 48 on the analytic gradient): 1.479 m for 600 m3 (the paper's initial
    heights range 0.1-5 m). ``info``: source slope (deg) at its centre, the
    thalweg's x of the energy-line reach for travel angles 20, 24, 30 deg
    from its top edge (``reach_24`` etc., inf beyond the domain), fan apex x."""
    g = _ShamTseng(**_bind("sham_tseng_like", params))
    _positive(volume=volume, half_width=half_width)
    if not 0 <= x_min < x_max < g.fan_start:
        raise _bad("x_max", x_max, f"0 <= x_min ({x_min}) < x_max < fan_start ({g.fan_start})")
    area = _surface_area(g.gradient, x_min, x_max, -half_width, half_width)
    xc = 0.5 * (x_min + x_max)
    info = {"slope_deg_at_centre": math.degrees(math.atan(float(g.thalweg_slope(xc)))),
            "fan_apex_x": g.fan_start + 2 * g.fan_transition, "surface_area": area}
    for a in (20, 24, 30):
        info[f"reach_{a}"] = g.reach(a, x_min)
    plan = (x_max - x_min) * 2 * half_width
    return Release(_rectangle(x_min, x_max, -half_width, half_width), volume / area, float(volume), plan,
                   info=info)


# ------------------------------------------------------------------ rough slope (real-ground checks)
@dataclass(frozen=True)
class _RoughSlope:
    height: float
    slope_length: float
    runout_length: float
    width: float
    gully_depth: float
    gully_width: float
    gully_spacing: float
    noise_rms: float
    noise_longest: float
    noise_shortest: float
    seed: int

    def __post_init__(self):
        _positive(height=self.height, slope_length=self.slope_length, runout_length=self.runout_length,
                  width=self.width, gully_width=self.gully_width, gully_spacing=self.gully_spacing,
                  noise_longest=self.noise_longest, noise_shortest=self.noise_shortest)
        for k in ("gully_depth", "noise_rms"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
                raise _bad(k, v, "a number >= 0 is required")
        if self.noise_shortest > self.noise_longest:
            raise _bad("noise_shortest", self.noise_shortest,
                       f"at most noise_longest ({self.noise_longest:g} m) is allowed")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise _bad("seed", self.seed, "an integer >= 0 is required")

    def waves(self):
        """The noise's plane waves: (amplitude, kx, ky, phase) arrays, one per
        octave and direction, amplitude ~ wavelength (a fractal surface of
        Hurst exponent 1), scaled to ``noise_rms`` overall."""
        rng = np.random.default_rng(self.seed)
        n_oct = max(1, int(math.floor(math.log2(self.noise_longest / self.noise_shortest))) + 1)
        lam = self.noise_longest * 0.5 ** np.arange(n_oct)
        per = 8  # directions per octave
        lam = np.repeat(lam, per)
        ang = rng.uniform(0.0, math.pi, lam.size)
        amp = lam / lam[0]
        amp *= self.noise_rms / math.sqrt(0.5 * float((amp * amp).sum())) if self.noise_rms > 0 else 0.0
        k = 2.0 * math.pi / lam
        return amp, k * np.cos(ang), k * np.sin(ang), rng.uniform(0.0, 2.0 * math.pi, lam.size)

    def z(self, X, Y):
        X, Y = np.asarray(X, dtype=float), np.asarray(Y, dtype=float)
        L, H = self.slope_length, self.height
        u = np.clip(X / L, 0.0, 1.0)
        z = H * (1.0 - u) ** 2  # concave: slope 2H/L at the top, 0 at x = L and on the runout
        on_slope = np.clip(1.0 - X / L, 0.0, 1.0)  # gullies fade out towards the runout
        yc = 0.25 * self.gully_spacing * np.sin(2.0 * math.pi * X / (3.0 * self.gully_spacing))
        d = np.mod(Y - yc + 0.5 * self.gully_spacing, self.gully_spacing) - 0.5 * self.gully_spacing
        z = z - self.gully_depth * on_slope * np.exp(-(d / self.gully_width) ** 2)
        amp, kx, ky, ph = self.waves()
        for a, p, q, f in zip(amp, kx, ky, ph):
            z = z + a * np.cos(p * X + q * Y + f)
        return z


def rough_slope(cell_size: float = 5.0, height: float = 500.0, slope_length: float = 1000.0,
                runout_length: float = 900.0, width: float = 500.0, gully_depth: float = 4.0,
                gully_width: float = 12.0, gully_spacing: float = 100.0, noise_rms: float = 1.5,
                noise_longest: float = 160.0, noise_shortest: float = 5.0, seed: int = 1,
                crs: str = LOCAL_CRS) -> Terrain:
    """Real-looking rough ground for the energy checks: a concave slope
    Z = H (1 - x/L)^2 for 0 <= x <= L (``height`` H, ``slope_length`` L: slope
    atan(2H/L) at the top, 0 at its foot), a horizontal runout to
    x = L + ``runout_length``, -width/2 <= y <= width/2; cut by gullies along
    the fall line (Gaussian cross-section of ``gully_depth`` and
    ``gully_width`` (m), every ``gully_spacing`` m across, meandering, fading
    out towards the foot); plus fractal noise: plane waves of wavelengths
    ``noise_longest`` down to ``noise_shortest`` (m, octaves, 8 random
    directions each, amplitude proportional to wavelength) of overall RMS
    ``noise_rms`` (m), random directions and phases from ``seed``. Z is a
    function of (x, y), so every cell size samples the same ground."""
    g = _RoughSlope(height, slope_length, runout_length, width, gully_depth, gully_width, gully_spacing,
                    noise_rms, noise_longest, noise_shortest, seed)
    return _grid(g.z, 0.0, slope_length + runout_length, -width / 2, width / 2, cell_size, crs)


def rough_slope_release(thickness: float = 2.0, x_min: float = 80.0, x_max: float = 180.0,
                        half_width: float = 60.0, **params) -> Release:
    """A rectangle x_min..x_max, -half_width..half_width near the top of the
    rough slope, ``thickness`` m thick (bed normal; the volume from the
    smooth slope's surface area, the noise and gullies ignored)."""
    g = _RoughSlope(**_bind("rough_slope", params))
    _positive(thickness=thickness, half_width=half_width)
    if not 0.0 <= x_min < x_max <= g.slope_length:
        raise _bad("x_max", x_max, f"0 <= x_min < x_max <= slope_length ({g.slope_length:g} m) is required")
    H, L = g.height, g.slope_length

    def grad(X, Y):
        return -2.0 * H / L * (1.0 - X / L), 0.0 * Y

    area = _surface_area(grad, x_min, x_max, -half_width, half_width)
    plan = (x_max - x_min) * 2 * half_width
    return Release(_rectangle(x_min, x_max, -half_width, half_width), float(thickness), thickness * area, plan)


# ------------------------------------------------------------------ registries
GENERATORS: Dict[str, Callable[..., Terrain]] = {
    "plane": plane,
    "plane_to_flat": plane_to_flat,
    "bump_lake": bump_lake,
    "smooth_bump": smooth_bump,
    "usgs_flume": usgs_flume,
    "sham_tseng_like": sham_tseng_like,
    "rough_slope": rough_slope,
}
RELEASES: Dict[str, Callable[..., Release]] = {
    "plane_to_flat": plane_to_flat_release,
    "usgs_flume": usgs_flume_release,
    "sham_tseng_like": sham_tseng_release,
    "rough_slope": rough_slope_release,
}
WALLS: Dict[str, Callable[..., List[np.ndarray]]] = {"usgs_flume": usgs_flume_walls}


def parameters(name: str) -> Dict[str, object]:
    """The generator's parameters and their defaults (cell_size excluded)."""
    sig = inspect.signature(_generator(name))
    return {k: p.default for k, p in sig.parameters.items() if k != "cell_size"}


def _generator(name: str):
    if name not in GENERATORS:
        raise TerrainError(f"bed.generated.name: {name!r} is not a known terrain; "
                           f"known: {', '.join(sorted(GENERATORS))}")
    return GENERATORS[name]


def _check_names(name: str, params: dict, extra=()):
    known = parameters(name)
    for k in params:
        if k not in known and k not in extra:
            listing = ", ".join([f"{p} (default {v!r})" for p, v in known.items()] + list(extra))
            raise TerrainError(f"{_P}: {k!r} is not a parameter of terrain {name!r}; its parameters: {listing}")
    for k, v in params.items():
        d = known.get(k)
        if isinstance(d, float) and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise _bad(k, v, "a number is required")
        if isinstance(d, str) and not isinstance(v, str):
            raise _bad(k, v, "a string is required")


def _bind(name: str, params: dict) -> dict:
    """The geometry parameters of ``name`` with defaults filled in (no cell_size, crs)."""
    _check_names(name, params)
    out = {k: v for k, v in parameters(name).items() if k != "crs"}
    out.update({k: v for k, v in params.items() if k != "crs"})
    return out


def build(name: str, cell_size: float, **params) -> Terrain:
    """The terrain ``name`` of GENERATORS on cells of ``cell_size`` (m)."""
    gen = _generator(name)
    _check_names(name, params)
    _positive(cell_size=cell_size)
    return gen(cell_size=float(cell_size), **params)


def release(name: str, **params) -> Release:
    """The suggested release of the shipped case on terrain ``name``; params:
    the generator's (cell_size ignored) plus the release function's own."""
    _generator(name)
    if name not in RELEASES:
        raise TerrainError(f"terrain {name!r} has no suggested release; "
                           f"terrains with one: {', '.join(sorted(RELEASES))}")
    fn = RELEASES[name]
    params = {k: v for k, v in params.items() if k != "cell_size"}
    own = [k for k in inspect.signature(fn).parameters if k != "params"]
    _check_names(name, params, extra=own)
    return fn(**params)


def walls(name: str, **params) -> List[np.ndarray]:
    """The reflecting polyline walls of terrain ``name`` (none for most)."""
    _generator(name)
    params = {k: v for k, v in params.items() if k != "cell_size"}
    _check_names(name, params)
    return WALLS[name](**params) if name in WALLS else []
