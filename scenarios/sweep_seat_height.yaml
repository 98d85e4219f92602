# Seat-height adaptation: three subjects (short, middle, tall; BMI 24, ankles 10 cm behind the
# knees) on seats from 0.80 to 1.25 times their knee height, QP and PD controllers with their
# defaults. People on a lower seat use a larger peak knee extensor moment, flex the trunk more
# and take longer (Schenkman et al. 1996; van der Kruk & Geijtenbeek 2024): the slopes of those
# metrics over the seat height are computed by components.sts.adaptation.
#   cosim sweep scenarios/sweep_seat_height.yaml --out results/sweeps/seat_height --workers 2
#   python -m components.sts.adaptation results/sweeps/seat_height
name: seat_height
description: sit-to-stand, seat height (fraction of knee height) x subject height, QP and PD controllers
base: sts_subject.yaml
set:
  postprocess: components.sts.report:summarize
  record.period_s: 0.01
design: grid
seed: 0
timeout_s: 300
axes:
  seat_knee_fraction: {key: values.seat_knee_fraction, range: [0.80, 1.25], num: 7, unit: "1"}
  height_m: {key: values.height_m, values: [1.55, 1.75, 1.95], unit: m}
group:
  controller:
    key: components.controller
    values:
      QP: {fmu: "builtin:qp_controller", period_s: 0.001, options: {mass_kg: $mass_kg, height_m: $height_m}}
      PD:
        fmu: builtin:pd_controller
        period_s: 0.001
        options: {mass_kg: $mass_kg, height_m: $height_m, seat_height_knee_fraction: $seat_knee_fraction,
                  ankle_behind_knee_m: $ankle_behind_knee_m}
metrics:
  outcome: outcome
  rise_time_s: rise_time_s
  peak_knee_extensor_torque_nm_per_kg: peak_knee_extensor_torque_nm_per_kg
  peak_hip_extensor_torque_nm_per_kg: peak_hip_extensor_torque_nm_per_kg
  peak_trunk_flexion_deg: peak_trunk_flexion_deg
  peak_feet_vertical_force_bw: peak_feet_vertical_force_bw
success: outcome == "stood"
map:
  x: seat_knee_fraction
  y: height_m
  metrics: [success, rise_time_s, peak_knee_extensor_torque_nm_per_kg, peak_trunk_flexion_deg]
