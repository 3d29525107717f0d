"""Names shared by the snapshot writer and reader (no h5py import here).

See ``docs/output_format.md`` for the full description of the output files.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

#: Version of the HDF5 layout, root attribute ``format_version``.
FORMAT_VERSION = 1
#: File names inside an output directory.
SNAPSHOTS_FILE = "snapshots.h5"
PARTIAL_FILE = "snapshots.partial.h5"
REPORT_JSON = "report.json"
REPORT_MD = "report.md"
#: Root ``status`` values: a run that ended well, and one that did not. A file
#: still saying 'running' was never finished (the process was killed).
#: ``left_dtm``: the flow ran off the DTM's edge (or into NODATA) before the
#: end time; its results up to then are complete, its runout reaches past the
#: DTM.
SUCCESS = ("complete", "stopped_at_rest", "left_dtm")
FAILURE = ("interrupted", "failed")

#: Optional per-phase snapshot datasets beyond records.SNAPSHOT_FIELDS that the
#: engine writes in some cases (name -> (unit, meaning)). Any other extra array
#: of a snapshot is written too, with empty units.
EXTRA_SNAPSHOT_FIELDS = {
    "surface_position": (
        "m",
        "particle position in the case frame, along the bed surface (inclined planes only; "
        "'position' is its horizontal projection) (N x d)",
    ),
    "elevation": ("m", "bed elevation under the particle (DTM beds only)"),
    "speed": ("m/s", "speed along the bed surface, sqrt(|v|^2 + (grad Z . v)^2) with v the map velocity "
              "(DTM beds only)"),
}

#: Time-series datasets in /timeseries (name -> (unit, meaning)).
TIMESERIES_FIELDS = {
    "time": ("s", "simulated time of the row"),
    "dt": ("s", "time step in use at that time"),
    "step": ("-", "number of steps taken"),
    "kinetic_energy": ("J (2D) or J/m (1D)", "kinetic energy of all phases"),
}
#: Per-phase time-series datasets in /timeseries/<phase>/; other keys of
#: MonitorRow.phases are written too, with empty units.
TIMESERIES_PHASE_FIELDS = {
    "front": ("m", "leading height contour (output.front_threshold) along the runout direction"),
    "rear": ("m", "trailing height contour along the runout direction"),
    "max_speed": ("m/s", "largest particle speed of the phase"),
    "volume": ("m^3 (2D) or m^2 (1D)", "summed particle volume of the phase"),
    "kinetic_energy": ("J (2D) or J/m (1D)", "kinetic energy of the phase"),
    "asleep": ("-", "particles of the phase asleep (a deposit at rest skipped, numerics.sleeping)"),
}


def partial_path(path: os.PathLike | str) -> Path:
    """The in-progress file for a final ``path``: snapshots.h5 -> snapshots.partial.h5."""
    p = Path(path)
    return p.with_name(p.stem + ".partial" + p.suffix)


def _plain(obj):
    """JSON-able form of numpy scalars/arrays; NaN and inf become None."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def json_text(obj, **kwargs) -> str:
    """Strict JSON (no NaN) of ``obj``, numpy values converted."""
    return json.dumps(_plain(obj), allow_nan=False, **kwargs)
