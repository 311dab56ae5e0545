name: paper_experiment
description: >
  The paper's experiment (Table 1): the leader drives a clockwise circle (centre (2.082, 1.079),
  radius 0.986 m, 121.8 s a lap) reproduced by constant inputs nu = 0.0508 m/s, omega = 0 from
  (1.10, 1.05, 121.3 deg, -30.63 deg) (docs/math.md; the stated nu = 0.8, omega = 0.4 reproduce
  neither). Followers start from the paper's postures and sit 0.45 m behind the leader at
  bearings -45 deg and +45 deg. Limits are those of a small lab robot.
defaults:
  model: fwds
  wheelbase: 0.5
  wheel_radius: 0.03
  limits: {max_speed: 0.3, max_steer_rate: 1.0, max_steer_deg: 89.0}
robots:
  leader:
    initial: {x: 1.10, y: 1.05, theta_deg: 121.3, phi_deg: -30.63}
  follower1:
    follows: leader
    slot: {distance: 0.45, bearing_deg: -45.0}
    initial: {x: 0.84, y: 0.63, theta_deg: -15.0, phi_deg: 45.0}
  follower2:
    follows: leader
    slot: {distance: 0.45, bearing_deg: 45.0}
    initial: {x: 1.49, y: 0.73, theta_deg: -15.0, phi_deg: -45.0}
leader_profile:
  - {kind: constant, nu: 0.0508, omega: 0.0}
controller:
  # The target moves at 0.05 m/s: per-metre gains this high still give time constants of 4 s.
  name: front_point
  gains: {k_x: 1.0, k_y: 25.0, k_psi: 10.0}
timing: {dt: 0.01, duration: 243.6}
realtime: {car_rate_hz: 100, controller_rate_hz: 50}
