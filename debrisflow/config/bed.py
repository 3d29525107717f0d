"""The bed of a case (``bed:``): horizontal, an inclined plane, or a DTM
(a raster file or a generated terrain), discriminated by ``type``."""

from __future__ import annotations

from typing import Annotated, Dict, Literal, Optional, Union

from pydantic import Field, StrictBool, StrictInt, field_validator, model_validator

from .base import Strict


class HorizontalBed(Strict):
    type: Literal["horizontal"] = Field("horizontal", description="A flat, horizontal bed (z = 0).")


class InclinedPlaneBed(Strict):
    type: Literal["inclined_plane"] = Field(
        description="A plane bed inclined at `angle_deg`. Case coordinates are then "
        "measured along the slope (x down the steepest descent when "
        "direction_deg = 0) and heights normal to it (Savage-Hutter frame)."
    )
    angle_deg: float = Field(
        ge=0.0, lt=90.0, description="Slope angle theta (deg), 0 <= theta < 90. Required."
    )
    direction_deg: float = Field(
        0.0,
        description="Downslope direction (deg, counter-clockwise from +x). "
        "In 1D only 0 (downhill towards +x) or 180 (towards -x). Default 0.",
    )


class GeneratedTerrain(Strict):
    name: str = Field(
        description="A terrain the project generates (debrisflow.terrain_library.GENERATORS): e.g. "
        "usgs_flume, sham_tseng_like, plane, plane_to_flat, bump_lake. Required."
    )
    cell_size: float = Field(gt=0.0, description="Cell size of the generated DTM (m), > 0. Required.")
    parameters: Dict[str, Union[float, int, bool, str]] = Field(
        default_factory=dict, description="Keyword parameters of the generator (see its docstring). Default none."
    )


class DtmBed(Strict):
    type: Literal["dtm"] = Field(
        description="A digital terrain model: the flow follows the surface z = Z(x, y) (2D only). Positions "
        "are map coordinates in the DTM's CRS; heights are measured normal to the bed."
    )
    file: Optional[str] = Field(
        None, description="Raster of elevations (m): any format rasterio reads (GeoTIFF, ESRI ASCII grid); "
        "projected CRS in metres, square north-up cells, NODATA outside the domain. Path relative to the "
        "case file. Give `file` or `generated`."
    )
    crs: Optional[str] = Field(
        None, description="CRS of the `file` raster when it has none of its own (an ESRI ASCII grid without "
        "`.prj`), e.g. 'EPSG:31287'; projected, in metres. If the raster has a CRS, it must be this one. "
        "Vector and raster inputs without a CRS are then taken in it. Default: the raster's own CRS."
    )
    generated: Optional[GeneratedTerrain] = Field(
        None, description="Build the DTM with a documented function instead of reading a file; it is "
        "written as <output>/rasters/elevation.tif."
    )
    smoothing: Union[Literal["auto"], float] = Field(
        "auto",
        description="The bed as the flow sees it: the DTM smoothed by a Gaussian of this standard deviation "
        "(m, >= 0), then one C2 spline through the cells, whose slope and curvature the particles feel. "
        "'auto': the particles' kernel support radius at release (2 x smoothing_ratio x particle_spacing), "
        "at least two DTM cells, so that slope and curvature are the flow's, not the cells' noise. 0: the "
        "cells as they are (spline through them). Planes are unchanged by it. Default auto.",
    )
    curvature: StrictBool = Field(
        True, description="Add the centripetal term v.K.v to the bed-normal gravity (MODEL.md section 3). "
        "Default true."
    )
    pressure: Literal["bed_normal", "vertical"] = Field(
        "bed_normal",
        description="bed_normal: Savage-Hutter, depth and hydrostatic pressure normal to the bed (exact on "
        "planes; right for thin flows on steep slopes). vertical: Saint-Venant, hydrostatic in the vertical, "
        "the pressure term in a well-balanced difference form, so a lake over any bed stays at rest to "
        "round-off; right for gentle slopes (it overestimates the driving by 1/cos^2 on steep ones). "
        "vertical is for a fluid phase alone. Default bed_normal.",
    )
    window_margin: float = Field(
        100.0, gt=0.0, description="Large DTMs are read in a window around the mass, this far beyond it (m), "
        "grown when the flow comes within half of it of the window's edge. Default 100."
    )
    full_read_cells: StrictInt = Field(
        4_000_000, ge=0, description="Read the whole DTM when it has at most this many cells (-), else "
        "windows. Default 4,000,000."
    )

    @field_validator("smoothing")
    @classmethod
    def _smoothing(cls, v):
        if v != "auto" and not (0.0 <= v <= 1.0e4):
            raise ValueError(f"bed.smoothing {v!r}: allowed 'auto' or a length 0 <= sigma <= 10000 (m)")
        return v

    @field_validator("crs")
    @classmethod
    def _crs(cls, v):
        # checked here, so that a batch finds a bad CRS before it runs anything (load_dtm checks it again
        # against the raster's own CRS)
        if v is None:
            return v
        from rasterio.crs import CRS
        from rasterio.errors import CRSError

        try:
            crs = CRS.from_user_input(v)
        except CRSError:
            raise ValueError("not a CRS PROJ knows; allowed: a projected CRS in metres, "
                             "e.g. 'EPSG:31287'") from None
        units = (crs.linear_units or "").lower() if crs.is_projected else ""
        if units not in ("metre", "meter", "m"):
            what = "geographic (degrees)" if crs.is_geographic else f"units {crs.linear_units!r}"
            raise ValueError(f"{what}; allowed: a projected CRS in metres, e.g. 'EPSG:31287'")
        return v

    @model_validator(mode="after")
    def _source(self):
        if (self.file is None) == (self.generated is None):
            raise ValueError("give either 'file' (a raster) or 'generated' (a built-in terrain), not both or neither")
        if self.crs is not None and self.file is None:
            raise ValueError("'crs' is the CRS of a DTM 'file'; a generated terrain has its own")
        return self


Bed = Annotated[Union[HorizontalBed, InclinedPlaneBed, DtmBed], Field(discriminator="type")]
