"""Where the mass starts and what it cannot cross: the initial regions
(``initial:``, their shapes discriminated by ``shape``: interval, rectangle,
polygon, disk, raster and polygon files) and the walls (``walls:``, by
``type``)."""

from __future__ import annotations

from typing import Annotated, List, Literal, Optional, Union

from pydantic import Field, StrictBool, field_validator, model_validator

from .base import MAX_HEIGHT, MAX_SPEED, Strict


class Interval(Strict):
    shape: Literal["interval"] = Field(description="1D interval [x_min, x_max] (m).")
    x_min: float = Field(description="Left end (m). Required.")
    x_max: float = Field(description="Right end (m), > x_min. Required.")

    @model_validator(mode="after")
    def _order(self):
        if not self.x_max > self.x_min:
            raise ValueError(f"x_max ({self.x_max}) must be greater than x_min ({self.x_min})")
        return self


class Rectangle(Strict):
    shape: Literal["rectangle"] = Field(description="2D axis-aligned rectangle (m).")
    x_min: float = Field(description="(m). Required.")
    x_max: float = Field(description="(m), > x_min. Required.")
    y_min: float = Field(description="(m). Required.")
    y_max: float = Field(description="(m), > y_min. Required.")

    @model_validator(mode="after")
    def _order(self):
        if not (self.x_max > self.x_min and self.y_max > self.y_min):
            raise ValueError("need x_max > x_min and y_max > y_min")
        return self


class Polygon(Strict):
    shape: Literal["polygon"] = Field(description="2D simple polygon, vertices [[x, y], ...] (m).")
    vertices: List[List[float]] = Field(min_length=3, description="At least 3 [x, y] pairs (m). Required.")

    @model_validator(mode="after")
    def _pairs(self):
        for v in self.vertices:
            if len(v) != 2:
                raise ValueError(f"each vertex must be [x, y], got {v}")
        return self


class Disk(Strict):
    shape: Literal["disk"] = Field(description="2D disk (m); particles on concentric rings.")
    center: List[float] = Field(description="[x, y] of the centre (m). Required.", min_length=2, max_length=2)
    radius: float = Field(gt=0.0, description="Radius (m), > 0. Required.")


class RasterRegion(Strict):
    shape: Literal["raster"] = Field(
        description="Initial mass from rasters on a DTM bed: a mixture `thickness` raster (with the "
        "region's `porosity` number or a `porosity_file`), or separate `h_s` and `h_w` rasters (m). A raster "
        "on another grid is resampled to the DTM's with a warning; another CRS is an error unless "
        "`reproject`. Particles sit on a lattice of numerics.particle_spacing where the thickness is "
        "positive; their volumes sum to the raster's volume."
    )
    thickness: Optional[str] = Field(None, description="Mixture thickness raster (m), path relative to the case file.")
    h_s: Optional[str] = Field(None, description="Solid height raster (m), with `h_w`.")
    h_w: Optional[str] = Field(None, description="Fluid height raster (m), with `h_s`.")
    porosity_file: Optional[str] = Field(None, description="Porosity raster (-, 0..1), instead of the region's `porosity` number.")
    reproject: StrictBool = Field(False, description="Reproject rasters in another CRS onto the DTM. Default false (an error).")

    @model_validator(mode="after")
    def _files(self):
        if self.thickness is not None and (self.h_s is not None or self.h_w is not None):
            raise ValueError("give either 'thickness' or ('h_s', 'h_w') rasters, not both")
        if self.thickness is None and self.h_s is None and self.h_w is None:
            raise ValueError("give a 'thickness' raster or 'h_s' and/or 'h_w' rasters")
        if self.porosity_file is not None and self.thickness is None:
            raise ValueError("'porosity_file' goes with a 'thickness' raster")
        return self


class PolygonsRegion(Strict):
    shape: Literal["polygons", "geojson"] = Field(
        description="Initial mass in the polygons of a vector file on a DTM bed (read with pyogrio: "
        "shapefile, GeoPackage, GeoJSON, ...), in the DTM's CRS. Each feature's thickness (m) is its "
        "`thickness_attribute`; a feature without a value there, or every feature when the layer has no such "
        "attribute, takes the region's `height` (or h_s + h_w). Where polygons overlap, the later feature "
        "wins. `geojson` is an alias of `polygons` (older cases)."
    )
    file: str = Field(description="Vector file of (multi)polygons (any format pyogrio reads), path relative "
                      "to the case file. Required.")
    layer: Optional[str] = Field(None, description="Layer of a file with several (e.g. a GeoPackage). Default: "
                                 "the only layer.")
    thickness_attribute: Optional[str] = Field(
        None, description="Numeric attribute holding each feature's thickness (m, >= 0). Default: "
        "`thickness` when the layer has it, else the region's constant height."
    )


Shape = Annotated[Union[Interval, Rectangle, Polygon, Disk, RasterRegion, PolygonsRegion], Field(discriminator="shape")]


class Region(Strict):
    """A region of initial mass: either (height, porosity) or (h_s, h_w)."""

    region: Shape = Field(description="Where the mass is: interval (1D), rectangle/polygon/disk (2D), "
                          "raster/polygons files (DTM bed).")
    height: Optional[float] = Field(None, ge=0.0, le=MAX_HEIGHT, description="Total flow depth h (m), with `porosity`. A "
                                    "`polygons` region may give `porosity` alone: each feature's thickness "
                                    "attribute is then its h.")
    porosity: Optional[float] = Field(
        None, ge=0.0, le=1.0, description="Porosity n = h_w / h (-), 0..1, with `height`."
    )
    h_s: Optional[float] = Field(None, ge=0.0, le=MAX_HEIGHT, description="Solid height h_s (m), with `h_w`.")
    h_w: Optional[float] = Field(None, ge=0.0, le=MAX_HEIGHT, description="Fluid height h_w (m), with `h_s`.")
    velocity: Optional[List[float]] = Field(
        None, description="Initial velocity of both phases, one component per dimension (m/s). Default 0."
    )
    solid_velocity: Optional[List[float]] = Field(
        None, description="Initial velocity of the solid only, overriding `velocity` (m/s). Default: `velocity`."
    )
    fluid_velocity: Optional[List[float]] = Field(
        None, description="Initial velocity of the fluid only, overriding `velocity` (m/s). Default: `velocity`."
    )

    @field_validator("velocity", "solid_velocity", "fluid_velocity")
    @classmethod
    def _sane_speed(cls, v):
        if v is not None and any(abs(c) > MAX_SPEED for c in v):
            raise ValueError(f"each component must be at most {MAX_SPEED:g} m/s in size, got {v}")
        return v

    profile: Literal["uniform", "paraboloid"] = Field(
        "uniform",
        description="Height profile: uniform, or paraboloid h (1 - r^2/R^2) over a disk (r from the centre, "
        "R the radius; V6) or an interval (r from its midpoint, R its half-length). Default uniform.",
    )

    surface_elevation: Optional[float] = Field(
        None, description="On a DTM bed, instead of `height`: fill the region up to this free-surface "
        "elevation (m), h = max(0, surface - Z) vertically, with `porosity` (a lake or a reservoir)."
    )
    thickness_factor: float = Field(
        1.0, gt=0.0, le=100.0,
        description="Scales every thickness of the region (its height or h_s, h_w, its rasters, its features' "
        "thickness attribute), so its volume (-), 0..100. Default 1. An ensemble's release_factor sets it on "
        "every region. Not with surface_elevation.",
    )
    thickness_measured: Literal["bed_normal", "vertical"] = Field(
        "bed_normal",
        description="On a DTM bed: the given heights or rasters are measured normal to the bed or "
        "vertically (m). Default bed_normal.",
    )

    @model_validator(mode="after")
    def _heights(self):
        if self.region.shape == "raster":
            r = self.region
            if self.height is not None or self.h_s is not None or self.h_w is not None:
                raise ValueError("a raster region takes its heights from the rasters: drop height/h_s/h_w")
            if r.thickness is not None and (self.porosity is None) == (r.porosity_file is None):
                raise ValueError("a 'thickness' raster needs the porosity: 'porosity' (a number) or "
                                 "region.porosity_file (a raster), one of them")
            if r.thickness is None and self.porosity is not None:
                raise ValueError("'porosity' goes with a 'thickness' raster, not with h_s/h_w rasters")
            return self
        if self.surface_elevation is not None:
            if self.thickness_factor != 1.0:
                raise ValueError("'thickness_factor' scales given thicknesses; a region filled to "
                                 "'surface_elevation' has none (change the surface instead)")
            if self.height is not None or self.h_s is not None or self.h_w is not None or self.porosity is None:
                raise ValueError("'surface_elevation' goes with 'porosity' (not with height, h_s or h_w)")
            return self
        if self.thickness_from_attribute():
            return self  # thickness from the vector file, split by 'porosity'
        a = self.height is not None or self.porosity is not None
        b = self.h_s is not None or self.h_w is not None
        if a and b:
            raise ValueError("give either (height, porosity) or (h_s, h_w), not both")
        if not a and not b:
            raise ValueError("give the heights: (height, porosity) or (h_s, h_w)")
        if a and (self.height is None or self.porosity is None):
            raise ValueError("'height' and 'porosity' go together")
        return self

    def thickness_from_attribute(self) -> bool:
        """A polygons region with `porosity` alone: every feature's thickness
        comes from the file's attribute (checked when the file is read)."""
        return (self.region.shape in ("polygons", "geojson") and self.porosity is not None
                and self.height is None and self.h_s is None and self.h_w is None and self.surface_elevation is None)

    def phase_heights(self) -> tuple[float, float]:
        """(h_s, h_w) in m (for a raster region, or polygons whose thickness is an
        attribute: which phases it has, as 1.0 / 0.0)."""
        if self.region.shape == "raster":
            r = self.region
            if r.thickness is not None:
                n = self.porosity
                return (1.0, 1.0) if n is None else (float(n < 1.0), float(n > 0.0))
            return float(r.h_s is not None), float(r.h_w is not None)
        if self.surface_elevation is not None or self.thickness_from_attribute():  # which phases, as 1.0 / 0.0
            return float(self.porosity < 1.0), float(self.porosity > 0.0)
        if self.height is not None:
            return (1.0 - self.porosity) * self.height, self.porosity * self.height
        return float(self.h_s or 0.0), float(self.h_w or 0.0)


# ------------------------------------------------------------------------ walls
class PointWall(Strict):
    type: Literal["point"] = Field(description="1D wall at x (m), reflecting.")
    x: float = Field(description="Wall position (m). Required.")


class PolylineWall(Strict):
    type: Literal["polyline"] = Field(description="2D reflecting wall along a polyline (a segment is 2 points).")
    points: List[List[float]] = Field(min_length=2, description="[[x, y], ...] (m), at least 2. Required.")
    closed: StrictBool = Field(False, description="Join the last point to the first. Default false.")

    @model_validator(mode="after")
    def _pairs(self):
        for p in self.points:
            if len(p) != 2:
                raise ValueError(f"each point must be [x, y], got {p}")
        ring = self.points + self.points[:1] if self.closed and len(self.points) > 2 else self.points
        for i, (a, b) in enumerate(zip(ring[:-1], ring[1:])):
            if a == b:
                j = (i + 1) % len(self.points)
                raise ValueError(f"points {i} and {j} are the same point {a}: a segment of zero length; "
                                 "consecutive points must differ")
        return self


Wall = Annotated[Union[PointWall, PolylineWall], Field(discriminator="type")]
