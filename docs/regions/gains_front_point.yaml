# Convergence time of front_point against its gains k_x and k_y, each from a quarter to 16 in
# octaves, from the paper's start on the default scenario (docs/regions.md).
#   ./fwds sweep docs/regions/gains_front_point.yaml --out runs/gains_front_point
scenario: default
controllers: [front_point]
axes:
  controller.gains.k_x: {list: [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0]}
  controller.gains.k_y: {list: [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0]}
