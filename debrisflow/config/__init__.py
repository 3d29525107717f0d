"""Case files: the schema (:mod:`.schema`), loading with readable errors
(:mod:`.loader`), the template and shipped cases (:mod:`.templates`) and the
generated reference (:mod:`.reference`)."""

from .loader import CaseError, LoadedCase, load_case

__all__ = ["CaseError", "LoadedCase", "load_case"]
