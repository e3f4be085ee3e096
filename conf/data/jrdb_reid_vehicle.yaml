defaults:
  - jrdb_reid
source:
  categories: [car]
input_hw: [128, 256]  # cars are wider than tall
