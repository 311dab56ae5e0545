name: jamming_comparison
description: >
  The paper's motivation: a conventional rear-drive follower and an FWDS follower on the same
  task. The leader drives a 2 m circle; both followers hold the same slot, whose target turns on
  a 0.501 m circle round the formation's centre, so following it needs a steering angle of
  86.4 deg. The conventional car's passive front wheel jams past 85 deg under drive (docs/math.md);
  the FWDS car steers there and keeps tracking.
defaults:
  wheelbase: 0.5
  wheel_radius: 0.05
  limits: {max_speed: 1.0, max_steer_rate: 2.0, max_steer_deg: 89.0, jam_angle_deg: 85.0}
robots:
  leader:
    model: fwds
    initial: {x: 0.0, y: 0.0, theta_deg: 0.0, phi_deg: 14.4775}
  conventional:
    model: conventional
    follows: leader
    slot: {distance: 1.52007, bearing_deg: -70.791}
    initial: {x: -0.8, y: 1.2, theta_deg: 90.0, phi_deg: 0.0}
  fwds:
    model: fwds
    follows: leader
    slot: {distance: 1.52007, bearing_deg: -70.791}
    initial: {x: -0.8, y: 1.2, theta_deg: 90.0, phi_deg: 0.0}
leader_profile:
  - {kind: circle, speed: 0.4, radius: 2.0, turn: left}
controller:
  name: front_point
timing: {dt: 0.01, duration: 60.0}
