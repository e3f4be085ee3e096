# One folder per run: ${paths.log_dir}/<task>/<train|evaluate|export>/<time>. JRMOT_RUN_ID (set
# once by scripts/slurm/train.sbatch) makes every node of a multi-node job choose the same folder;
# on one machine the DDP ranks get rank 0's folder from Lightning's launcher.
run:
  dir: ${paths.log_dir}/${task_name}/${hydra.job.name}/${oc.env:JRMOT_RUN_ID,${now:%Y-%m-%d}_${now:%H-%M-%S}}
sweep:
  dir: ${paths.log_dir}/${task_name}/${hydra.job.name}_multirun/${oc.env:JRMOT_RUN_ID,${now:%Y-%m-%d}_${now:%H-%M-%S}}
  subdir: ${hydra.job.num}
job_logging:
  handlers:
    file:
      filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
