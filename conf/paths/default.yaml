# root_dir: where you launched from (Hydra does not change the working directory).
root_dir: ${hydra:runtime.cwd}
# data_dir: datasets; the generated sample set is ${paths.data_dir}/sample_jrdb.
data_dir: ${oc.env:JRMOT_DATA,data}
log_dir: ${oc.env:JRMOT_LOGS,logs}
# output_dir: this run's folder, created by Hydra (checkpoints, tensorboard, logs).
output_dir: ${hydra:runtime.output_dir}
