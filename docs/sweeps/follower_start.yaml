# Where follower1 may start (x, and its heading) for each law to bring it to its slot: the
# default scenario's first 20 s, 5 starting x by 20 Latin-hypercube headings, on the four laws.
#   ./fwds sweep docs/sweeps/follower_start.yaml --out runs/sweep
scenario: default
controllers: [front_point, cascade, backstepping, paper]
duration: 20.0
axes:
  robots.follower1.initial.x: {grid: [-3.0, 1.0, 5]}
  robots.follower1.initial.theta_deg: {uniform: [-90.0, 90.0]}
samples: {count: 20, method: latin, seed: 1}
chunk: 100
