# python train.py -m hydra/launcher=slurm hydra.sweep.dir=/shared/cskill/fb +domain=fb arch=cs,c,s seed=0,1,2,3,4,5
# One SLURM job per run (hydra-submitit-launcher). A job that hits its time limit or is
# preempted is requeued (max_num_timeout) and resumes from its run directory's checkpoint;
# give hydra.sweep.dir explicitly so that re-submitting the same sweep later finds the same runs.
defaults:
  - submitit_slurm

timeout_min: 720
cpus_per_task: 8          # the run's evaluator uses them (workers=0: one process per core)
mem_gb: 8
tasks_per_node: 1
nodes: 1
max_num_timeout: 20
partition: null           # your partition
additional_parameters: {}
