"""The local Dask cluster of the sweeps (:func:`cosim.thesis.sweep.run_sweep`, ``armcosim conclusions``):
one worker process per core, with settings that leave the cores to the cases."""
import contextlib
import logging
import os
import signal
import threading

__all__ = ["CLUSTER_CONFIG", "local_cluster", "quiet_distributed_logs"]

#: Dask settings of the sweep's own cluster (:func:`local_cluster`). Its processes share the cores
#: with the cases: on two cores with two workers every CPU-second Dask spends is taken from a case.
#: Dask's defaults cost about 0.12 of a core when idle (the scheduler, nannies and client of this
#: process 0.05, each worker 0.035) -- the workers' statistical profiler sampling the running task
#: every 10 ms, a 20 ms event-loop health tick in every server, memory checks every 0.1 s, system
#: metrics every 0.5 s -- and these settings about 0.02. The profile and the metrics feed only a
#: dashboard, which this cluster does not have; the health check and the memory limits stay on,
#: less often. One case per worker thread at a time (``worker-saturation`` 1.0, Dask's default
#: 1.1 rounds up to two): a case queued on a busy worker while another worker is idle would wait
#: there at the end of a sweep.
CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "500ms",
    "distributed.scheduler.worker-saturation": 1.0,
}


def local_cluster(workers=None):
    """A local Dask cluster, one worker process per core (or ``workers``), for
    :func:`cosim.thesis.sweep.run_sweep` -- or for several of them (pass its ``scheduler_address``);
    close it when done.

    Its workers ignore SIGINT: a Ctrl-C in a terminal reaches the whole process group, and only this
    process should handle it (it stops the cluster). Its Dask settings are :data:`CLUSTER_CONFIG` (Dask's
    own configuration of this process is left as it was). This process' environment is left as it was:
    distributed sets its workers' variables (MALLOC_TRIM_THRESHOLD_, OMP_NUM_THREADS, PYTHONHASHSEED,
    ...) in it before it spawns them, and every later subprocess would inherit them (a BLAS limited to
    one thread, another allocator policy: MALLOC_TRIM_THRESHOLD_=65536 is what made pythonfmu 0.7.0's
    exit-time heap corruption, worked around in armcosim_pythonfmu_workarounds, show in ``fmpy simulate``).
    """
    import dask.distributed  # optional at import: only sweeps need it (binds dask: dask.config)

    environment = dict(os.environ)
    try:
        # the scheduler and the nannies read the settings as they start, and hand them to the workers
        with _interrupts_ignored(), dask.config.set(CLUSTER_CONFIG):  # the worker processes inherit SIGINT's
            return dask.distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                 dashboard_address=None)
    finally:
        os.environ.clear()
        os.environ.update(environment)


@contextlib.contextmanager
def _interrupts_ignored():
    """SIGINT ignored while worker processes are started (they inherit it): a Ctrl-C in a terminal
    reaches the whole process group, and only this process should handle it (it stops the cluster)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def quiet_distributed_logs():
    """(Run in a worker of our own cluster when a sweep is interrupted: its cancelled case is not news.)"""
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
