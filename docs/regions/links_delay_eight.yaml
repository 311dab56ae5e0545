# Every follower's posture link delayed, with the leader predicted forward over the delay
# (model) and without (none), on the figure-eight's first 40 s (one eight: the leader's
# inputs change, so a prediction holding them is not exact) (docs/regions.md).
#   ./fwds sweep docs/regions/links_delay_eight.yaml --out runs/links_delay_eight --workers 2
scenario: figure_eight
controllers: [front_point, cascade, backstepping, paper]
duration: 40.0
axes:
  links.posture.delay: {list: [0.0, 0.05, 0.1, 0.2, 0.3, 0.5]}
  links.prediction.kind: {list: [model, none]}
chunk: 8
