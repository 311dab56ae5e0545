name: gap
description: >
  Three FWDS followers pass a 1.6 m gap between two walls (x from 14 m to 22 m) behind a leader
  driving straight at 1 m/s: the triangle becomes a column at 6 s, in good time, and the
  triangle is called again at 22 s, as the leader leaves the gap with the column still in it.
  Unfiltered the spreading followers clip the walls' ends; the safety filter holds each one in
  the gap until it is clear, and all reach their slots.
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
    initial: {x: -1.8, y: 1.0, theta_deg: 0.0, phi_deg: 0.0}
  follower2:
    follows: leader
    initial: {x: -1.8, y: -1.0, theta_deg: 0.0, phi_deg: 0.0}
  follower3:
    follows: follower1
    initial: {x: -3.4, y: 2.0, theta_deg: 0.0, phi_deg: 0.0}
shape: {kind: triangle, spacing: 2.0}
transition: {distance_rate: 0.5, bearing_rate_deg: 15.0}
obstacles:
  - {polygon: [[14.0, 0.8], [22.0, 0.8], [22.0, 4.0], [14.0, 4.0]]}
  - {polygon: [[14.0, -4.0], [22.0, -4.0], [22.0, -0.8], [14.0, -0.8]]}
events:
  - {t: 6.0, shape: {kind: column}}
  - {t: 22.0, shape: {kind: triangle}}
safety: {enabled: true}
leader_profile:
  - {kind: straight, speed: 1.0}
controller:
  name: front_point
timing: {dt: 0.01, duration: 40.0}
realtime: {car_rate_hz: 100, controller_rate_hz: 50}
convergence_threshold: 0.05
