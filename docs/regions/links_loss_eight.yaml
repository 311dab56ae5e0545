# Every follower's posture link losing a share of the leader's postures (independent loss,
# three seeds), with and without prediction, on the figure-eight's first 40 s (one eight)
# (docs/regions.md).
#   ./fwds sweep docs/regions/links_loss_eight.yaml --out runs/links_loss_eight --workers 2
scenario: figure_eight
controllers: [front_point, cascade, backstepping, paper]
duration: 40.0
axes:
  links.posture.loss: {list: [0.0, 0.2, 0.4, 0.6, 0.8]}
  links.posture.seed: {list: [1, 2, 3]}
  links.prediction.kind: {list: [model, none]}
chunk: 8
