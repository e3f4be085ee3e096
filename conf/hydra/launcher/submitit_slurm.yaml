# @package hydra.launcher
# Multirun jobs submitted to Slurm: pip install "jrmot[slurm]" (hydra-submitit-launcher), then
#   python -m jrmot_train.train -m hydra/launcher=submitit_slurm trainer=ddp experiment=jrdb_reid
# Each job runs tasks_per_node x nodes processes; Lightning's SLURMEnvironment wires DDP.
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 720
nodes: ${trainer.num_nodes}
tasks_per_node: ${trainer.devices}  # one process per GPU, as Lightning expects under Slurm
gpus_per_node: ${trainer.devices}
cpus_per_task: 8
mem_gb: 64
name: ${task_name}
partition: null
qos: null
comment: null
constraint: null
exclude: null
gres: null
cpus_per_gpu: null
gpus_per_task: null
mem_per_gpu: null
mem_per_cpu: null
account: null
signal_delay_s: 120
max_num_timeout: 0
additional_parameters: {}
array_parallelism: 16
setup: null
