# SLURM through submitit: `python recipes/pqda_sac.py -m hydra/launcher=slurm seed=0,1,2 algo=sac,pqda`.
# The plugin's own `submitit_slurm` with this project's settings; override any of them on the command line
# (`hydra.launcher.partition=gpu`) or copy this file. Every field of the plugin: hydra-submitit-launcher's config.py.
defaults:
  - submitit_slurm
  - _self_

timeout_min: 720            # wall-clock limit of one job (a paper-scale run on one GPU: ~6.5 h in the paper)
cpus_per_task: 10           # CPU cores of a job: renderers for collect.workers plus the update thread(s)
gpus_per_node: 1            # one GPU per job (a run uses one device)
tasks_per_node: 1           # one process per job: the recipe is a single-process trainer
mem_gb: 64                  # host RAM of a job (the replay buffer memmap lives here unless buffer.scratch_dir)
partition: null             # your cluster's partition (null: its default)
array_parallelism: 64       # jobs of the array running at once
max_num_timeout: 0          # requeues after a timeout or preemption: set it with resume=auto (the requeued job continues its checkpoint)
submitit_folder: ${hydra.sweep.dir}/.submitit/%j  # submitit's pickles and each job's stdout/stderr
