name: delayed_link
description: >
  The default triangle with an imperfect broadcast: follower1 hears the leader's posture
  200 ms late, with 10 % of the postures lost and a 1 s outage at 20 s; follower2 hears it
  on a perfect link. Each follower predicts the leader forward by a posture's age (the
  default), and slows to a stop when its newest posture is older than 0.5 s.
defaults:
  model: fwds
  wheelbase: 0.5
  wheel_radius: 0.05
  limits: {max_speed: 3.0, max_steer_rate: 3.0, max_steer_deg: 89.0}
robots:
  leader:
    initial: {x: 2.0, y: 1.0, theta_deg: 30.0, phi_deg: 5.74}
  follower1:
    follows: leader
    slot: {distance: 1.9, bearing_deg: -45.0}
    initial: {x: 1.5, y: 1.5, theta_deg: -15.0, phi_deg: 45.0}
  follower2:
    follows: leader
    slot: {distance: 1.9, bearing_deg: 45.0}
    initial: {x: 1.5, y: 0.5, theta_deg: -15.0, phi_deg: -45.0}
leader_profile:
  - {kind: circle, speed: 1.0, radius: 5.0, turn: left}
controller:
  name: front_point
timing: {dt: 0.01, duration: 40.0}
realtime: {car_rate_hz: 100, controller_rate_hz: 50}
convergence_threshold: 0.05
links:
  followers:
    follower1:
      posture: {delay: 0.2, loss: 0.1, outages: [[20.0, 21.0]], seed: 1}
