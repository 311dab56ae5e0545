# Every follower's posture link delayed, with the leader predicted forward over the delay
# (model) and without (none), on the default scenario's first 30 s (docs/regions.md).
#   ./fwds sweep docs/regions/links_delay.yaml --out runs/links_delay --workers 2
scenario: default
controllers: [front_point, cascade, backstepping, paper]
duration: 30.0
axes:
  links.posture.delay: {list: [0.0, 0.05, 0.1, 0.2, 0.3, 0.5]}
  links.prediction.kind: {list: [model, none]}
chunk: 8
