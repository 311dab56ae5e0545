name: circle_1m
description: >
  A tight 1 m circle at 0.3 m/s (21 s a lap). Followers 0.4 m behind at -45 deg and +45 deg:
  their target paths stay outside the wheelbase (0.5 m) of the centre, so both
  references are feasible (at 0.6 m behind-left, the target would not be).
defaults:
  model: fwds
  wheelbase: 0.5
  wheel_radius: 0.05
  limits: {max_speed: 1.0, max_steer_rate: 2.0, max_steer_deg: 89.0}
robots:
  leader:
    initial: {x: 0.0, y: 0.0, theta_deg: 0.0, phi_deg: 30.0}
  follower1:
    follows: leader
    slot: {distance: 0.4, bearing_deg: -45.0}
    initial: {x: -0.6, y: 0.3, theta_deg: -15.0, phi_deg: 30.0}
  follower2:
    follows: leader
    slot: {distance: 0.4, bearing_deg: 45.0}
    initial: {x: -0.4, y: -0.4, theta_deg: -15.0, phi_deg: -30.0}
leader_profile:
  - {kind: circle, speed: 0.3, radius: 1.0, turn: left}
controller:
  name: front_point
timing: {dt: 0.01, duration: 63.0}
