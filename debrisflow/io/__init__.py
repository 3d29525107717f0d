"""Result files of a run: the HDF5 snapshot file (writer and reader).

See ``docs/output_format.md``. Main entry points::

    from debrisflow.io import SnapshotWriter, open_results
"""

from debrisflow.io.results import Results, SnapshotReader, open_results
from debrisflow.io.snapshots import SnapshotWriter

__all__ = ["SnapshotWriter", "SnapshotReader", "Results", "open_results"]
