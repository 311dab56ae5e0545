# Convergence time of paper against its gains k1 and k2, each from a quarter to 16 in
# octaves, from the paper's start on the default scenario (docs/regions.md).
#   ./fwds sweep docs/regions/gains_paper.yaml --out runs/gains_paper
scenario: default
controllers: [paper]
axes:
  controller.gains.k1: {list: [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0]}
  controller.gains.k2: {list: [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0]}
