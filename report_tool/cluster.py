"""Dask plumbing: a LocalCluster by default, any scheduler when given an address.

Every simulation of the report is one Dask task (report_tool.worker). The FMU's bytes are
scattered to all workers once; the worker functions are pickled by value, so workers of
a remote cluster need only the Python packages (fmpy, numpy), not this repository.
"""

import hashlib
import logging
import operator
import sys
import time
from pathlib import Path

from . import worker


class Sweep:
    """Record of one batch of tasks: name, count, wall time, failures."""

    def __init__(self, name, runs, wall, failed):
        self.name, self.runs, self.wall, self.failed = name, runs, wall, failed

    @property
    def rate(self):
        return self.runs / self.wall if self.wall > 0 else float("nan")


class Runner:
    def __init__(self, fmu_path, scheduler=None, workers=2, progress=True):
        import cloudpickle
        from distributed import Client, LocalCluster

        cloudpickle.register_pickle_by_value(worker)
        for name in ("distributed", "tornado", "bokeh"):
            logging.getLogger(name).setLevel(logging.ERROR)
        self.progress = progress
        self.fmu_path = Path(fmu_path)
        data = self.fmu_path.read_bytes()
        self.sha256 = hashlib.sha256(data).hexdigest()
        self.cluster = None
        if scheduler:
            self.client = Client(scheduler)
            self.where = f"scheduler {scheduler}"
        else:
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                        processes=True, dashboard_address=None,
                                        silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
            self.where = f"LocalCluster, {workers} worker processes x 1 thread"
        self.n_workers = len(self.client.scheduler_info().get("workers", {}))
        self.data = self.client.scatter(data, broadcast=True, hash=False)
        # The task functions travel as scattered data: distributed pickles a top-level
        # object of a by-value module with cloudpickle, so the workers need not import
        # report_tool; the task itself is operator.call(function, ...), from the stdlib.
        self.functions = {name: self.client.scatter(getattr(worker, name), broadcast=True, hash=False)
                          for name in ("simulate", "identify")}
        self.sweeps = []

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def map(self, name, func, specs):
        """Run worker.<func>(fmu_bytes, sha, spec) for every spec as Dask tasks, with a progress
        bar; results in the order of specs. Wall time and rate go into self.sweeps."""
        from distributed import as_completed
        from tqdm import tqdm

        fn = self.functions[func]
        started = time.perf_counter()
        futures = [self.client.submit(operator.call, fn, self.data, self.sha256, spec, pure=False)
                   for spec in specs]
        index = {f.key: i for i, f in enumerate(futures)}
        results = [None] * len(futures)
        bar = tqdm(total=len(futures), desc=f"{name:<22}", unit="run", file=sys.stderr,
                   disable=not self.progress, dynamic_ncols=True, mininterval=0.5)
        for fut in as_completed(futures):
            results[index[fut.key]] = fut.result()
            bar.update(1)
        bar.close()
        wall = time.perf_counter() - started
        failed = sum(1 for r in results if not r["ok"])
        self.sweeps.append(Sweep(name, len(specs), wall, failed))
        return results
