"""Where the members run: Dask (``dask.distributed``).

* Default: a LocalCluster on this machine: ``workers`` worker processes of
  one task thread each (``--jobs``, default: one per core), each member on
  ``cores // workers`` Numba threads, as ``--jobs`` shares the cores in a
  batch (a single worker's members keep their automatic choice between one
  thread and all cores, debrisflow/threads.py). A worker process keeps the engine it
  imported, so Numba's kernels load once per worker, not once per member.
* ``--scheduler tcp://HOST:PORT`` (or ``DEBRISFLOW_SCHEDULER``): an existing
  cluster whose workers have debrisflow installed. The members' input files
  are checked on every worker (size and sha256 of the path the client sees);
  if one worker does not see them, their bytes are scattered to every worker
  once and each member writes them into its temporary folder. Each member's
  numerics.threads is then the case's own (0: the worker machine's cores).

A worker that dies (killed, out of memory) loses the member it ran; the
scheduler gives it to another worker (Dask's own rescheduling), so the
ensemble completes on the workers left.
"""

from __future__ import annotations

import logging
import os
import threading
from dataclasses import dataclass, field
from typing import Dict, Optional

SCHEDULER_ENV = "DEBRISFLOW_SCHEDULER"
#: Set to 1: always send the input files with the tasks, even to workers that see the same paths
#: (a slow network filesystem; and the tests of the shipping path).
SHIP_ENV = "DEBRISFLOW_SHIP_INPUTS"


def default_workers(cores: int) -> int:
    """Members run at once on this machine: one per core, each on one thread.
    Members side by side use the cores better than one member on all of them
    (benchmarks/results/ensemble.md: 16 Sham-Tseng-like members took 57 s on
    2 workers x 1 thread against 135 s on 1 worker x 2 threads)."""
    return max(1, cores)


@dataclass
class Executor:
    """A Dask client and, when none was given, its LocalCluster."""

    scheduler: Optional[str] = None
    workers: int = 1
    cores: int = 1
    client: object = None
    cluster: object = None
    local: bool = True
    threads: int = 0  # numerics.threads given to each member (0: the case's own)
    _inputs: Dict[str, object] = field(default_factory=dict)

    def start(self) -> "Executor":
        from distributed import Client, LocalCluster

        logging.getLogger("distributed").setLevel(logging.ERROR)
        if self.scheduler:
            try:
                self.client = Client(self.scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise ConnectionError(f"cannot reach the Dask scheduler {self.scheduler}: {exc}") from None
            self.local = False
            self.threads = 0
            info = self.client.scheduler_info()
            self.workers = len(info.get("workers", {}))
        else:
            environ = dict(os.environ)  # LocalCluster sets OMP_NUM_THREADS=1 and more in this process too
            try:
                self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                            dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
            finally:
                os.environ.clear()
                os.environ.update(environ)
            self.client = Client(self.cluster)
            self.client.run(ignore_interrupts)
            logging.getLogger(__name__).info("Dask dashboard: %s", self.client.dashboard_link)
            self.local = True
            share = max(1, self.cores // self.workers)
            # a member with every core keeps numerics.threads 0: its run times one thread against all
            # (debrisflow/threads.py); a smaller share is given as it is
            self.threads = 0 if share >= self.cores else share
        return self

    def describe(self) -> str:
        if self.local:
            per = f"{self.threads} thread(s)" if self.threads else f"automatic threads (1 or {self.cores})"
            return f"a LocalCluster of {self.workers} worker(s), {per} per member"
        return f"the Dask scheduler {self.scheduler} ({self.workers} worker(s))"

    def ship(self, files: Dict[str, str]) -> Optional[object]:
        """Make the input files ``files`` ({name under inputs/: absolute path})
        reach the members: None when every worker sees them at the same path
        (always on a LocalCluster), else the future of {name: bytes} scattered
        to every worker once."""
        from .task import fingerprint, probe

        if not files or (self.local and not forced()):
            return None
        if not forced():
            expected = {p: fingerprint(p) for p in files.values()}
            missing = self.client.run(probe, expected)
            if not any(missing.values()):
                return None
        data = {name: open(p, "rb").read() for name, p in files.items()}
        return self.client.scatter(data, broadcast=True, hash=True)

    def submit(self, payload: dict, inputs=None):
        from .task import run_member

        return self.client.submit(run_member, payload, inputs, key=f"member-{payload['id']}-{payload['attempt']}",
                                  pure=False)

    def close(self) -> None:
        # a heartbeat cut short by the shutdown is not the user's business
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        for thing in (self.client, self.cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:  # noqa: BLE001 - shutting down; a dead cluster has nothing to close
                    pass
        self.client = self.cluster = None

    def close_in_background(self) -> threading.Thread:
        """Start :meth:`close` in a thread and return it (join it before the
        process ends): the cluster's shutdown, most of a second of waiting for
        the worker processes to end, overlaps the client's products."""
        closing = threading.Thread(target=self.close, name="debrisflow-cluster-close")
        closing.start()
        return closing


def ignore_interrupts() -> None:
    """In a LocalCluster's worker (``client.run``, its main thread): ignore
    Ctrl-C, SIGTERM and SIGHUP. A terminal's Ctrl-C, or a batch system's
    SIGTERM, goes to the whole process group, and a worker killed by it would
    lose its member's results; the client alone acts on it and stops the
    members itself (task.stop), which mark their results interrupted."""
    import signal

    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_IGN)


def scheduler_address(given: Optional[str]) -> Optional[str]:
    return given or os.environ.get(SCHEDULER_ENV) or None


def forced() -> bool:
    return os.environ.get(SHIP_ENV, "") not in ("", "0")
