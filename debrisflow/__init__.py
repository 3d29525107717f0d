"""debrisflow: a two-phase depth-integrated SPH model of debris flows.

Grains and pore water are two sets of SPH particles (Pastor et al. 2017).
Run a case from the shell with ``debrisflow run case.yaml``; from Python use
:mod:`debrisflow.api` (importing the package changes nothing in the process:
the command line tunes its own, see :mod:`debrisflow.process`).
"""

__version__ = "0.1.0"
