"""Process-wide settings that make runs faster, applied by the command line
and its worker processes, never by importing the library.

:func:`tune` sets them: Numba's OpenMP threads wait passively
(``OMP_WAIT_POLICY=PASSIVE``, unless the environment sets it) and glibc keeps
freed memory for the next step (:func:`keep_freed_memory`, unless
``DEBRISFLOW_SYSTEM_MALLOC=1``). ``debrisflow run`` calls it at its start, a
batch's workers at theirs; a program or notebook that uses
:mod:`debrisflow.api` may call it first (the threads' wait policy must be set
before Numba starts its threads) or leave its process as it is.

Why: with the default spin, two runs at once on two cores, two threads each,
took 143 s where one thread each took 6.7 s (hundreds of scenarios are run
side by side): each spins on the cores the other needs. Passive waiting:
7.0 s, for 7 % more on a single run of 1,500 particles on an idle machine
(benchmarks/results/threads.md).
"""

from __future__ import annotations

import ctypes
import os

HEAP_ARRAYS_UP_TO = 1 << 30  # bytes: glibc serves arrays up to this from its heap (keep_freed_memory)
HEAP_KEEP_UP_TO = 1 << 31  # bytes of free heap top kept before glibc returns memory to the system


def keep_freed_memory() -> bool:
    """Have glibc's malloc serve large arrays from its heap and keep freed
    memory for reuse, instead of mapping fresh pages for every array above
    its threshold (at most 32 MB by default) and unmapping them when freed.
    Each step allocates arrays of tens to hundreds of MB (the neighbour
    lists, the packed rows of the sums), and fresh pages are zeroed by the
    kernel on first touch, one fault at a time. Measured at 100,000
    particles per phase on two threads (benchmarks/throughput.py's
    disordered dam break, 2026-12-16): 8 % of a step with two phases (0.857
    -> 0.788 s) and 3 % with one (0.207 -> 0.201 s; the list scan keeps its
    own buffer, neighbours.ScanBuffer). The price: freed memory stays with
    the process, and the heap's holes raise the peak by 11 % with two
    phases (4.2 -> 4.65 kB per particle) and 17 % with one (3.0 -> 3.5 kB);
    memory is returned to the system only above HEAP_KEEP_UP_TO of free
    heap top. Process-wide and idempotent; returns False
    (and does nothing) where the C library is not glibc."""
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):  # no C library by that name, or not glibc's
        return False
    m_trim_threshold, m_mmap_threshold = -1, -3  # glibc's malloc.h
    return bool(mallopt(m_mmap_threshold, HEAP_ARRAYS_UP_TO)) and bool(mallopt(m_trim_threshold, HEAP_KEEP_UP_TO))


def tune() -> None:
    """Apply both settings to this process (see the module text); idempotent."""
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    if os.environ.get("DEBRISFLOW_SYSTEM_MALLOC", "") not in ("1", "true", "yes"):
        keep_freed_memory()
