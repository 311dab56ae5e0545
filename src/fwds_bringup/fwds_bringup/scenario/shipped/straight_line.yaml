name: straight_line
description: >
  The leader drives straight at 1 m/s; the followers converge onto a triangle 1.9 m behind.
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
  - {kind: straight, speed: 1.0}
controller:
  name: front_point
timing: {dt: 0.01, duration: 30.0}
