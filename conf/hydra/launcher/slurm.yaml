# An example SLURM launcher (hydra-submitit-launcher): one array job per sweep, one CPU per job.
#   hybridslam-run -m +experiment=comparison hydra/launcher=slurm hydra.launcher.partition=NAME
# or directly hydra/launcher=submitit_slurm with your own keys. Every key of submitit_slurm can
# be set here or on the command line (hydra.launcher.KEY=...). The episode cache must be on a
# file system every node sees: set cache_dir=/shared/path/hybridslam-cache. Tested through
# hydra/launcher=submitit_local (the same code path without SLURM): tests/test_launchers.py.
defaults:
  - submitit_slurm

timeout_min: 60           # per job; the reference (10 000 particles) takes ~40 s per episode
cpus_per_task: 1
tasks_per_node: 1
mem_gb: 4
nodes: 1
array_parallelism: 128    # jobs running at once
partition: null           # your cluster's partition
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
