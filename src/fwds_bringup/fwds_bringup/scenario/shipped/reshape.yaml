name: reshape
description: >
  Three FWDS followers pass a gap in file: the leader drives straight at 1 m/s, then a gentle
  left curve; the third follower holds its slot behind the first (a chain). The triangle
  becomes a column at 10 s; at 17 s the third follower follows the second instead (a
  platoon, keeping its place), its slot behind it moves out at 22 s, the second follower's
  law is retuned at 26 s, and the formation takes its triangle again at 30 s. Every change
  moves the slots within the transition limits, each follower to the new point nearest it.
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
    initial: {x: -1.8, y: 1.0, theta_deg: -10.0, phi_deg: 0.0}
  follower2:
    follows: leader
    initial: {x: -1.8, y: -1.0, theta_deg: 10.0, phi_deg: 0.0}
  follower3:
    follows: follower1
    initial: {x: -3.4, y: 1.8, theta_deg: 0.0, phi_deg: 0.0}
shape: {kind: triangle, spacing: 2.0}
transition: {distance_rate: 0.5, bearing_rate_deg: 15.0}
events:
  - {t: 10.0, shape: {kind: column}}
  - {t: 17.0, follows: {robot: follower3, follows: follower2}}
  - {t: 22.0, slot: {robot: follower3, distance: 3.0, bearing_deg: 20.0}}
  - {t: 26.0, gains: {robot: follower2, k_x: 1.5, k_y: 6.0}}
  - {t: 30.0, shape: {kind: triangle}}
leader_profile:
  - {kind: straight, speed: 1.0, duration: 18.0}
  - {kind: circle, speed: 1.0, radius: 15.0, turn: left}
controller:
  name: front_point
timing: {dt: 0.01, duration: 45.0}
realtime: {car_rate_hz: 100, controller_rate_hz: 50}
convergence_threshold: 0.05
