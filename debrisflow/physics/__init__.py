"""Pointwise physical laws (drag, basal friction) as small @njit functions."""
