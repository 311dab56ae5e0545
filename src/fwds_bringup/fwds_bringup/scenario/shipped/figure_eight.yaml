name: figure_eight
description: >
  A closed figure-eight at 1 m/s, one eight every 40 s (tightest turn radius 2.6 m), three
  eights; followers 1.9 m behind at -45 deg and +45 deg.
defaults:
  model: fwds
  wheelbase: 0.5
  wheel_radius: 0.05
  limits: {max_speed: 3.0, max_steer_rate: 3.0, max_steer_deg: 89.0}
robots:
  leader:
    initial: {x: 0.0, y: 0.0, theta_deg: 0.0, phi_deg: 0.0}
  follower1:
    follows: leader
    slot: {distance: 1.9, bearing_deg: -45.0}
    initial: {x: -0.5, y: 0.5, theta_deg: -15.0, phi_deg: 45.0}
  follower2:
    follows: leader
    slot: {distance: 1.9, bearing_deg: 45.0}
    initial: {x: -0.5, y: -0.5, theta_deg: -15.0, phi_deg: -45.0}
leader_profile:
  - {kind: figure_eight, speed: 1.0, period: 40.0}
controller:
  name: front_point
timing: {dt: 0.01, duration: 120.0}
