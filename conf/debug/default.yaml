# @package _global_
# Base of the debug presets: CPU, one process, no workers, one epoch, DEBUG logging.
task_name: debug
callbacks: null
logger: null
trainer:
  max_epochs: 1
  accelerator: cpu
  devices: 1
  detect_anomaly: true
data:
  num_workers: 0
hydra:
  job_logging:
    root:
      level: DEBUG
