# A wrong latency estimate: the QP's state predictor told a fixed 20, 40 or 60 ms, or the link's
# latency off by -50 % or +50 %, against actual feedback latencies of 0-80 ms, at three
# controller periods. The plain QP and the exact estimate are in sweep_latency_compensation.yaml.
#   cosim sweep scenarios/sweep_latency_estimate.yaml --out results/sweeps/latency_estimate --workers 2
name: latency_estimate
description: sit-to-stand, controller period x feedback latency, QP with a wrong latency estimate
base: sts_nominal.yaml
set:
  postprocess: components.sts.report:summarize
  record.period_s: 0.01
  values.latency_s: 0.0
  values.period_s: 0.001
  components.controller.period_s: $period_s
  components.controller.options.sample_period_s: $period_s
  components.controller.options.max_latency_compensation_s: 0.2
design: grid
seed: 0
timeout_s: 180
axes:
  period_s:
    key: values.period_s
    values: [0.001, 0.005, 0.01]
    unit: s
  latency_s:
    key: [links.feedback.latency_s, values.latency_s]
    values: [0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.08]
    unit: s
group:
  estimate:
    key: components.controller.parameters.latency_compensation_s
    values:
      20 ms: 0.02
      40 ms: 0.04
      60 ms: 0.06
      50 % low: ${0.5 * latency_s}
      50 % high: ${1.5 * latency_s}
metrics:
  outcome: outcome
  stood_up: stood_up
  physically_valid: physically_valid
  rise_time_s: rise_time_s
  seat_off_fraction: seat_off_fraction
  peak_feet_vertical_force_bw: peak_feet_vertical_force_bw
  peak_hip_extensor_torque_nm_per_kg: peak_hip_extensor_torque_nm_per_kg
  peak_knee_extensor_torque_nm_per_kg: peak_knee_extensor_torque_nm_per_kg
  peak_trunk_flexion_deg: peak_trunk_flexion_deg
  min_cop_margin_after_seat_off_m: min_cop_margin_after_seat_off_m
  qp_failures: get("qp_failures")
success: outcome == "stood"
map:
  x: latency_s
  y: period_s
  metrics: [success, rise_time_s, min_cop_margin_after_seat_off_m]
prediction:
  function: components.sts.prediction:standing_stability
  options: {period_axis: period_s, latency_axis: latency_s}
  compare: success
