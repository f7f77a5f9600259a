"""``--engine dask``: the map's batches as tasks on a dask cluster (optional dependency)."""

from __future__ import annotations

from drillstring_common.errors import ConfigError


def run_chunks(sc, chunks, scheduler: str | None, progress=None):
    """The batches' results in order; ``progress(points)`` as each batch comes back."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ConfigError("--engine dask needs dask[distributed] (pip install "
                          "'dask[distributed]')") from None
    from drillstring_sim.maps.batch import run_batch

    if scheduler:
        client = Client(scheduler)
        cluster = None
    else:
        # A throw-away cluster on this host: scheduler, workers and dashboard on loopback only.
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [client.submit(run_batch, sc, w, v, pure=False) for w, v in chunks]
        if progress is not None:
            sizes = {f.key: w.size for f, (w, _) in zip(futures, chunks)}
            done = 0
            for f in as_completed(futures):
                done += sizes[f.key]
                progress(done)
        return client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
