"""debrisflow: a two-phase depth-integrated SPH model of debris flows.

Grains and pore water are two sets of SPH particles (Pastor et al. 2017).
Run a case from the shell with ``debrisflow run case.yaml``; from Python use
:mod:`debrisflow.api`.
"""

import os

# Numba's OpenMP threads wait for work without spinning, unless the user chose
# otherwise. With the default spin, two runs at once on two cores, two threads
# each, took 143 s where one thread each took 6.7 s (hundreds of scenarios are
# run side by side): each spins on the cores the other needs. Passive waiting:
# 7.0 s, for 7 % more on a single run of 1,500 particles on an idle machine
# (README "Threads"). Read by the OpenMP runtime when Numba first starts it.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"
