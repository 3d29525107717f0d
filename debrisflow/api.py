"""The Python interface of debrisflow (used by the command line).

run_case and postprocess are added by the engine work.
"""

from debrisflow.config.loader import CaseError, load_case  # noqa: F401
