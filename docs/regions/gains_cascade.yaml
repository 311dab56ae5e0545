# Convergence time of cascade against its gains k0 and lam, each from a quarter to 16 in
# octaves, from the paper's start on the default scenario (docs/regions.md).
#   ./fwds sweep docs/regions/gains_cascade.yaml --out runs/gains_cascade
scenario: default
controllers: [cascade]
axes:
  controller.gains.k0: {list: [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0]}
  controller.gains.lam: {list: [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0]}
