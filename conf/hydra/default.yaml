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
# --help: how to call the entry point, then Hydra's list of config groups and the composed config
help:
  app_name: jrmot-${hydra.job.name}
  header: |
    ${hydra.help.app_name}: jrmot's Hydra entry point (docs/training.md).
      jrmot-train experiment=<recipe> [debug=fast_dev_run] [key=value ...]
      jrmot-evaluate experiment=<recipe> ckpt_path=PATH
      jrmot-export ckpt_paths=[A.ckpt,B.ckpt] bundle_dir=DIR
    The recipes are the experiment group below; any key of the config can be overridden.
