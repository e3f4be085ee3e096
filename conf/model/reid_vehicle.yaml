# The paper keeps a separate appearance feature for cars: the same module, its own bundle key.
defaults:
  - reid
export_name: reid_vehicle
