# Where follower1 may start for each law to bring it to its slot: x and y within 3 m of the
# paper's start (1.5, 1.5) and four headings, the paper's -15 deg and a quarter turn apart,
# on the default scenario's first 30 s (docs/regions.md).
#   ./fwds sweep docs/regions/start.yaml --out runs/start --workers 2
scenario: default
controllers: [front_point, cascade, backstepping, paper]
duration: 30.0
axes:
  robots.follower1.initial.theta_deg: {list: [-15.0, 75.0, 165.0, -105.0]}
  robots.follower1.initial.x: {grid: [-1.5, 4.5, 13]}
  robots.follower1.initial.y: {grid: [-1.5, 4.5, 13]}
chunk: 200
