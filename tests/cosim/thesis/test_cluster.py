"""cosim.thesis.cluster: the sweeps' local Dask cluster and its settings."""
from cosim.thesis.cluster import CLUSTER_CONFIG, local_cluster


def _dask_settings():
    """(Run in a worker: the Dask settings it runs with.)"""
    import dask

    return {key: dask.config.get(key) for key in CLUSTER_CONFIG}


def test_a_local_cluster_runs_with_the_sweep_settings_and_leaves_this_process_configuration_alone():
    """CLUSTER_CONFIG reaches the scheduler and every worker process (the profiler off, one case per
    worker thread at a time: a case never waits on a busy worker while another is idle); this
    process' own Dask configuration is what it was."""
    import dask
    from dask.distributed import Client

    before = {key: dask.config.get(key) for key in CLUSTER_CONFIG}
    assert before != CLUSTER_CONFIG  # Dask's defaults differ: the test can fail
    with local_cluster(2) as cluster, Client(cluster) as client:
        assert list(client.run(_dask_settings).values()) == [CLUSTER_CONFIG, CLUSTER_CONFIG]
        assert cluster.scheduler.WORKER_SATURATION == 1.0
        assert {key: dask.config.get(key) for key in CLUSTER_CONFIG} == before
    assert {key: dask.config.get(key) for key in CLUSTER_CONFIG} == before
