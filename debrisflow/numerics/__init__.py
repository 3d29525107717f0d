"""SPH numerics: kernels, neighbour cell lists, summation heights, right-hand
side, integrators. Kernels see only arrays and floats."""
