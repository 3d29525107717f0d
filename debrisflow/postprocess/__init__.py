"""Post-processing of a run's results: the report (``report``) and the PNG
plots (``plots``, imports matplotlib). See ``docs/output_format.md``."""
