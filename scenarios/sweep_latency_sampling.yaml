# Robustness of the sit-to-stand to sampling and feedback latency: controller period x latency
# of the feedback link (body -> controller), QP and PD controllers side by side, with the
# linear stability prediction about quiet standing drawn over the maps.
#   cosim sweep scenarios/sweep_latency_sampling.yaml --out results/sweeps/latency_sampling --workers 2
#   cosim plot results/sweeps/latency_sampling
name: latency_sampling
description: sit-to-stand, controller period x feedback latency, QP and PD controllers
base: sts_nominal.yaml
set:
  # the summary without figures, on a 100 Hz record: the metrics need no more
  postprocess: components.sts.report:summarize
  record.period_s: 0.01
  # duration_s stays at the base's 4 s: the nominal rise is stood by ~2.9 s (0.5 s hold
  # included), a delayed one later; the standing time after it is what shows a standing
  # posture that drifts or rings (upright_at_end), and a run's wall time is mostly start-up.
design: grid
seed: 0
timeout_s: 120
axes:
  period_s:
    # both FMUs discretise at build time: the communication period and the FMU's own sample
    # period always take the same value
    key: [components.controller.period_s, components.controller.options.sample_period_s]
    values: [0.001, 0.002, 0.005, 0.01, 0.02]
    unit: s
  latency_s:
    key: links.feedback.latency_s
    values: [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    unit: s
group:
  controller:
    # the whole component is swapped: its options refer to the subject the base scenario
    # states once (values: 92 kg, 1.93 m), and for the PD to the seated start its reference is
    # planned from (the base body's seat and knee angle, as in sts_pd.yaml); the period axes
    # apply on top
    key: components.controller
    values:
      QP: {fmu: "builtin:qp_controller", options: {mass_kg: $mass_kg, height_m: $height_m}}
      PD: {fmu: "builtin:pd_controller", options: {mass_kg: $mass_kg, height_m: $height_m,
                                                   seat_height_m: $seat_height_m, knee_angle_rad: $knee_angle_rad}}
metrics:
  # what the body did (components/sts/metrics.py): stood, did_not_finish, stayed_seated,
  # sat_back, fell, or invalid when a physical-validity check failed
  outcome: outcome
  stood_up: stood_up
  physically_valid: physically_valid
  rise_time_s: rise_time_s
  peak_feet_vertical_force_bw: peak_feet_vertical_force_bw
  min_cop_margin_after_seat_off_m: min_cop_margin_after_seat_off_m
  # the PD reports no QP diagnostics: empty for it
  qp_failures: get("qp_failures")
# success is the outcome: stood up, still standing at the end (HAT, knee, hip within 10 deg of
# upright and the CoM still), and no physical-validity check failed (a run whose feet pull the
# floor, whose CoP leaves the foot or whose contacts leave their friction cone is never a success)
success: outcome == "stood"
map:
  x: latency_s
  y: period_s
  metrics: [success, stood_up, physically_valid, rise_time_s, peak_feet_vertical_force_bw, min_cop_margin_after_seat_off_m, qp_failures]
prediction:
  function: components.sts.prediction:standing_stability
  options: {period_axis: period_s, latency_axis: latency_s}
  compare: success
