name: crossing
description: >
  Two FWDS followers swap sides behind a leader driving straight at 1 m/s: at 4 s the left
  follower's slot moves to the right and the right one's to the left, both through the slot
  straight behind the leader at once. Unfiltered their footprints overlap; the safety filter
  keeps them apart (0.56 m at the closest), and both reach their new slots.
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
    slot: {distance: 2.0, bearing_deg: -40.0}
    initial: {x: -1.5, y: 1.3, theta_deg: 0.0, phi_deg: 0.0}
  follower2:
    follows: leader
    slot: {distance: 2.0, bearing_deg: 40.0}
    initial: {x: -1.5, y: -1.3, theta_deg: 0.0, phi_deg: 0.0}
transition: {distance_rate: 0.5, bearing_rate_deg: 20.0}
events:
  - {t: 4.0, slot: {robot: follower1, distance: 2.0, bearing_deg: 40.0}}
  - {t: 4.0, slot: {robot: follower2, distance: 2.0, bearing_deg: -40.0}}
safety: {enabled: true}
leader_profile:
  - {kind: straight, speed: 1.0}
controller:
  name: front_point
timing: {dt: 0.01, duration: 20.0}
realtime: {car_rate_hz: 100, controller_rate_hz: 50}
convergence_threshold: 0.05
