name: circle_10m_5ms
description: >
  A 10 m circle at 5 m/s (12.6 s a lap), 60 s: almost five laps. Followers 1.9 m behind at
  -45 deg and +45 deg, starting from the paper's relative postures.
defaults:
  model: fwds
  wheelbase: 0.5
  wheel_radius: 0.05
  limits: {max_speed: 10.0, max_steer_rate: 10.0, max_steer_deg: 89.0}
robots:
  leader:
    initial: {x: 0.0, y: 0.0, theta_deg: 0.0, phi_deg: 2.866}
  follower1:
    follows: leader
    slot: {distance: 1.9, bearing_deg: -45.0}
    initial: {x: -0.5, y: 0.5, theta_deg: -15.0, phi_deg: 45.0}
  follower2:
    follows: leader
    slot: {distance: 1.9, bearing_deg: 45.0}
    initial: {x: -0.5, y: -0.5, theta_deg: -15.0, phi_deg: -45.0}
leader_profile:
  - {kind: circle, speed: 5.0, radius: 10.0, turn: left}
controller:
  name: front_point
timing: {dt: 0.01, duration: 60.0}
