# What latency compensation buys: controller period x feedback latency, for the plain QP, the QP
# with its state predictor given the link's latency (exact estimate) and the PD, maps side by
# side, with the linear stability prediction about quiet standing (predictor in the loop) drawn
# over them.
#   cosim sweep scenarios/sweep_latency_compensation.yaml --out results/sweeps/latency_compensation --workers 2
#   cosim plot results/sweeps/latency_compensation
name: latency_compensation
description: sit-to-stand, controller period x feedback latency, QP, QP with latency compensation, PD
base: sts_nominal.yaml
set:
  # the summary without figures, on a 100 Hz record: the metrics need no more
  postprocess: components.sts.report:summarize
  record.period_s: 0.01
  # the latency and the period are also values, so that a controller can be told the latency
  values.latency_s: 0.0
  values.period_s: 0.001
design: grid
seed: 0
timeout_s: 180
axes:
  period_s:
    # the communication period and the FMU's own sample period always take the same value
    key: values.period_s
    values: [0.001, 0.002, 0.005, 0.01, 0.02]
    unit: s
  latency_s:
    # the link's latency, and the value a compensating controller is given
    key: [links.feedback.latency_s, values.latency_s]
    values: [0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.08]
    unit: s
group:
  controller:
    key: components.controller
    values:
      QP: {fmu: "builtin:qp_controller", period_s: $period_s,
           options: {mass_kg: $mass_kg, height_m: $height_m, sample_period_s: $period_s}}
      # the predictor is told the link's latency; its history covers estimates up to 0.2 s
      QP compensated: {fmu: "builtin:qp_controller", period_s: $period_s,
                       options: {mass_kg: $mass_kg, height_m: $height_m, sample_period_s: $period_s,
                                 max_latency_compensation_s: 0.2},
                       parameters: {latency_compensation_s: $latency_s}}
      PD: {fmu: "builtin:pd_controller", period_s: $period_s,
           options: {mass_kg: $mass_kg, height_m: $height_m, sample_period_s: $period_s,
                     seat_height_m: $seat_height_m, knee_angle_rad: $knee_angle_rad}}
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
# stood up, still standing at the end, and physically valid (components/sts/metrics.py)
success: outcome == "stood"
map:
  x: latency_s
  y: period_s
  metrics: [success, rise_time_s, peak_feet_vertical_force_bw, min_cop_margin_after_seat_off_m, qp_failures]
prediction:
  function: components.sts.prediction:standing_stability
  options: {period_axis: period_s, latency_axis: latency_s}
  compare: success
