name: paper_simulation
description: >
  The paper's simulation as stated (Figure 4): d = 0.5 m, leader from (2, 1, 30 deg, -0.01 rad)
  with constant inputs nu = 5 m/s and omega = 0.01 rad/s (so it spirals inwards, docs/math.md),
  followers from (1.5, 1.5, -15 deg, 45 deg) and (1.5, 0.5, -15 deg, -45 deg), l = 1.9 m,
  k1 = 2.3, k2 = 1.3, on the paper's printed controller. Bearing fix: -45 deg and +45 deg (the
  paper's 45 deg for both would put both followers on one point).
defaults:
  model: fwds
  wheelbase: 0.5
  wheel_radius: 0.05
  limits: {max_speed: 10.0, max_steer_rate: 10.0, max_steer_deg: 89.0}
robots:
  leader:
    initial: {x: 2.0, y: 1.0, theta_deg: 30.0, phi_deg: -0.5729578}
  follower1:
    follows: leader
    slot: {distance: 1.9, bearing_deg: -45.0}
    initial: {x: 1.5, y: 1.5, theta_deg: -15.0, phi_deg: 45.0}
  follower2:
    follows: leader
    slot: {distance: 1.9, bearing_deg: 45.0}
    initial: {x: 1.5, y: 0.5, theta_deg: -15.0, phi_deg: -45.0}
leader_profile:
  - {kind: constant, nu: 5.0, omega: 0.01}
controller:
  name: paper
  gains: {k1: 2.3, k2: 1.3}
timing: {dt: 0.01, duration: 30.0}
