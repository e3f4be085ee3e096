# root_dir: where you launched from (Hydra does not change the working directory).
root_dir: ${hydra:runtime.cwd}
# data_dir: datasets; the generated sample set is ${paths.data_dir}/sample_jrdb.
data_dir: ${oc.env:JRMOT_DATA,data}
# jrdb_root: the JRDB 2019 download folder, the one holding train_dataset_with_activity/ and
# test_dataset_without_labels/ (set it once: paths.jrdb_root=/datasets/jrdb, or env JRMOT_JRDB).
# Every jrdb_* recipe reads jrdb_train; splits are JRDB's official ones (docs/jrdb.md) unless
# that root holds a splits.json. Check a download with: jrmot-check-data ${paths.jrdb_root}
jrdb_root: ${oc.env:JRMOT_JRDB,${paths.data_dir}/jrdb}
jrdb_train: ${paths.jrdb_root}/train_dataset_with_activity
jrdb_test: ${paths.jrdb_root}/test_dataset_without_labels
# cache_dir: derived data (e.g. cached fusion features); never written into a dataset folder.
cache_dir: ${oc.env:JRMOT_CACHE,cache}
log_dir: ${oc.env:JRMOT_LOGS,logs}
# output_dir: this run's folder, created by Hydra (checkpoints, tensorboard, logs).
output_dir: ${hydra:runtime.output_dir}
