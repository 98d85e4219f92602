# Jitter on the feedback link against the QP's state predictor: link latency x jitter (extra
# delay uniform over whole steps in [0, jitter_s], the newest sample that has arrived is used),
# the plain QP, the predictor told the latency, and the predictor told the mean delay
# (latency + jitter / 2), at 1 kHz. Two seeds per point: each draws its own jitter.
#   cosim sweep scenarios/sweep_latency_jitter.yaml --out results/sweeps/latency_jitter --workers 2
name: latency_jitter
description: sit-to-stand, feedback latency x jitter, QP with and without latency compensation, 1 kHz
base: sts_nominal.yaml
set:
  postprocess: components.sts.report:summarize
  record.period_s: 0.01
  values.latency_s: 0.0
  values.jitter_s: 0.0
design: grid
seed: 0
replicates: 2
timeout_s: 240
axes:
  latency_s:
    key: [links.feedback.latency_s, values.latency_s]
    values: [0.02, 0.06]
    unit: s
  jitter_s:
    key: [links.feedback.jitter_s, values.jitter_s]
    values: [0.0, 0.01, 0.02]
    unit: s
group:
  controller:
    key: components.controller
    values:
      QP: {fmu: "builtin:qp_controller", options: {mass_kg: $mass_kg, height_m: $height_m}}
      QP told the latency: {fmu: "builtin:qp_controller",
                            options: {mass_kg: $mass_kg, height_m: $height_m, max_latency_compensation_s: 0.2},
                            parameters: {latency_compensation_s: $latency_s}}
      QP told the mean delay: {fmu: "builtin:qp_controller",
                               options: {mass_kg: $mass_kg, height_m: $height_m, max_latency_compensation_s: 0.2},
                               parameters: {latency_compensation_s: "${latency_s + jitter_s / 2}"}}
metrics:
  outcome: outcome
  rise_time_s: rise_time_s
  peak_feet_vertical_force_bw: peak_feet_vertical_force_bw
  peak_hip_extensor_torque_nm_per_kg: peak_hip_extensor_torque_nm_per_kg
  peak_knee_extensor_torque_nm_per_kg: peak_knee_extensor_torque_nm_per_kg
  min_cop_margin_after_seat_off_m: min_cop_margin_after_seat_off_m
  qp_failures: get("qp_failures")
success: outcome == "stood"
map:
  x: latency_s
  y: jitter_s
  metrics: [success, rise_time_s, min_cop_margin_after_seat_off_m]
  aggregate: mean
