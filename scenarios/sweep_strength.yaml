# Weakness: the strength of every joint's torque generators from a young adult's (1.0) down to
# 0.3, on two chair heights, with the QP and PD controllers, each knowing the subject's
# strength (it scales their torque bounds). Unilateral feet and activation dynamics, as in
# sts_human.yaml. Where does rising fail, and how do trunk flexion, rise time and the knee's
# share of the extensor effort change before it does?
#   cosim sweep scenarios/sweep_strength.yaml --out results/sweeps/strength --workers 2
#   cosim plot results/sweeps/strength
name: strength
description: sit-to-stand with torque generators, strength 1.0 to 0.3 x two chair heights, QP and PD
base: sts_human.yaml
set:
  postprocess: components.sts.report:summarize
  record.period_s: 0.01
  # a weak rise is slower: one more second than the base
  duration_s: 5.0
design: grid
seed: 0
timeout_s: 180
axes:
  strength:
    # the body's generators and the controller's knowledge of them
    key: [components.body.parameters.strength, components.controller.parameters.strength]
    values: [1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3]
    unit: ""
  seat_height_m:
    key: components.body.parameters.seat_height_m
    values: [0.42, 0.45]
    unit: m
group:
  controller:
    # the whole component is swapped (its options repeat the base's subject); the strength
    # axis applies on top
    key: components.controller
    values:
      QP: {fmu: "builtin:qp_controller", options: {mass_kg: 92.0, height_m: 1.93}, period_s: 0.001,
           parameters: {actuator_model: 2, strength: 1.0}}
      PD: {fmu: "builtin:pd_controller", options: {mass_kg: 92.0, height_m: 1.93, knee_angle_rad: 1.95},
           period_s: 0.001, parameters: {actuator_model: 2, strength: 1.0}}
metrics:
  outcome: outcome
  physically_valid: physically_valid
  stood_up: stood_up
  rise_time_s: rise_time_s
  seat_off_s: seat_off_s
  peak_trunk_flexion_deg: peak_trunk_flexion_deg
  peak_plate_vertical_force_bw: peak_plate_vertical_force_bw
  # share of the knee in the peak extensor torques the generators delivered (N.m, both legs)
  peak_hip_torque_nm: peak("body.tau_actual_hip")
  peak_knee_torque_nm: peak("body.tau_actual_knee")
  knee_share: >-
    peak("body.tau_actual_knee") / (peak("body.tau_actual_knee") + peak("body.tau_actual_hip"))
  torque_at_limit_s: check_torque_at_limit_s
  # how the motion ended (stood, sat_back, fell, ...) whatever the validity checks say, and
  # whether the body is back on the chair at the end
  motion: motion
  back_on_chair: final("body.chair_contact") > 0.5
  qp_failures: get("qp_failures")
  upright_at_end: >-
    abs(final("body.q_knee")) < 0.1745 and abs(final("body.q_hip")) < 0.1745
    and abs(final("body.q_ankle") + final("body.q_knee") + final("body.q_hip")) < 0.1745
    and abs(final("body.com_vx")) < 0.05 and abs(final("body.com_vy")) < 0.05
# a success stood up, still stands at the end and broke no physical-validity check
success: stood_up and upright_at_end and physically_valid
map:
  x: strength
  y: seat_height_m
  metrics: [success, rise_time_s, peak_trunk_flexion_deg, knee_share, back_on_chair, torque_at_limit_s]
