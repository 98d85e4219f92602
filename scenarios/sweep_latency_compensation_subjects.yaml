# Latency compensation on subjects and chairs it was not built on: three subjects of
# sts_subject.yaml (height, BMI, seat height in knee heights, ankles behind the knees), feedback
# latency x compensation off/on (the estimate then equals the link's latency), QP at 1 kHz.
#   cosim sweep scenarios/sweep_latency_compensation_subjects.yaml --out results/sweeps/latency_compensation_subjects --workers 2
name: latency_compensation_subjects
description: sit-to-stand of three subjects, feedback latency x latency compensation off/on, QP at 1 kHz
base: sts_subject.yaml
set:
  postprocess: components.sts.report:summarize
  record.period_s: 0.01
  values.latency_s: 0.0
  values.compensated: 0
  components.controller.options.max_latency_compensation_s: 0.2
  components.controller.parameters.latency_compensation_s: ${compensated * latency_s}
design: grid
seed: 0
timeout_s: 240
axes:
  latency_s:
    key: [links.feedback.latency_s, values.latency_s]
    values: [0.0, 0.03, 0.05, 0.07, 0.09]
    unit: s
  compensated:
    key: values.compensated
    values: [0, 1]
group:
  subject:
    key: values
    values:
      small, high seat: {height_m: 1.58, bmi: 21.0, mass_kg: "${bmi * height_m ** 2}", seat_knee_fraction: 1.15,
                         ankle_behind_knee_m: 0.12, latency_s: 0.0, compensated: 0}
      tall, heavy: {height_m: 1.90, bmi: 31.0, mass_kg: "${bmi * height_m ** 2}", seat_knee_fraction: 1.10,
                    ankle_behind_knee_m: 0.10, latency_s: 0.0, compensated: 0}
      medium, feet back: {height_m: 1.70, bmi: 25.0, mass_kg: "${bmi * height_m ** 2}", seat_knee_fraction: 1.05,
                          ankle_behind_knee_m: 0.14, latency_s: 0.0, compensated: 0}
metrics:
  outcome: outcome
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
  y: compensated
  metrics: [success, rise_time_s, min_cop_margin_after_seat_off_m]
