"""Run a protodisk suite on a Slurm cluster with dask-jobqueue.

    pip install "protodisk[clusters]"     # dask-jobqueue
    python examples/suites/slurm.py examples/suites/planet_mass.toml

Each Slurm job is one Dask worker running one simulation at a time on
`cores` cores. Jobs may be preempted: Dask retries the run on another
worker, which resumes it from its last checkpoint (set
output.checkpoint_every_minutes in the base run file to what a preemption
may cost you). For HTCondor use `HTCondorCluster(cores=..., memory=...,
disk=...)`, for PBS `PBSCluster`, with the same code otherwise.
"""

import sys

from dask_jobqueue import SLURMCluster
from distributed import Client

from protodisk.sweep import run_suite

THREADS_PER_RUN = 8

cluster = SLURMCluster(
    cores=THREADS_PER_RUN,
    processes=1,  # one simulation per job
    memory="16GB",
    walltime="24:00:00",
    queue="normal",  # your partition
    job_extra_directives=["--requeue"],
)
cluster.adapt(minimum_jobs=1, maximum_jobs=24)
with Client(cluster) as client:
    table = run_suite(sys.argv[1], client=client, threads_per_run=THREADS_PER_RUN)
print(table[["name", "migration_rate_au_per_yr", "classification"]])
