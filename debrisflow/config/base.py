"""What every model of the case schema shares: :class:`Strict` and the bounds
of a case's magnitudes."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

G_DEFAULT = 9.81  # m/s^2: the default gravity


#: Sane bounds of a case's magnitudes: beyond them no debris flow is meant, and the
#: arithmetic overflows (a gravity or a height of 1e308 gave a division by zero).
MAX_GRAVITY = 100.0  # m/s^2: ten times the Earth's
MAX_HEIGHT = 1000.0  # m: a flow depth; deeper water is a lake (surface_elevation)
MAX_SPEED = 1000.0  # m/s: ten times any debris flow's


class Strict(BaseModel):
    """Base: unknown keys are errors, assignment is validated, and NaN or
    infinite numbers are refused everywhere (a bound like gt=0 alone would
    let +inf through). Booleans and integers are strict (StrictBool,
    StrictInt: 1 is not true, 2.0 is not 2); numbers given as text convert."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)
