run_directory:
  _target_: jrmot_train.callbacks.RunDirectory
  output_dir: ${paths.output_dir}
