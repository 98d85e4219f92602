# A population on a range of chairs: Latin hypercube over the subject's height and BMI, the
# seat height as a fraction of the knee height and the foot placement, both controllers with
# their defaults (no per-case tuning: each run's subject reaches the body, the controller's
# internal model and, for the PD, the start its path is planned from, through the base's values).
#   cosim sweep scenarios/sweep_population.yaml --out results/sweeps/population --workers 2
#   cosim plot results/sweeps/population
name: population
description: sit-to-stand of a population (height, BMI, seat height, foot placement), QP and PD controllers
base: sts_subject.yaml
set:
  postprocess: components.sts.report:summarize
  record.period_s: 0.01
design: lhs
samples: 100
seed: 14
timeout_s: 300
axes:
  height_m: {key: values.height_m, range: [1.50, 2.00], unit: m}
  bmi: {key: values.bmi, range: [18.0, 35.0], unit: kg/m2}
  seat_knee_fraction: {key: values.seat_knee_fraction, range: [0.80, 1.25], unit: "1"}
  ankle_behind_knee_m: {key: values.ankle_behind_knee_m, range: [0.0, 0.15], unit: m}
group:
  controller:
    # the whole component is swapped; both read the subject (and the PD the seated start)
    # from the base scenario's values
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
  stood_up: stood_up
  rise_time_s: rise_time_s
  seat_off_fraction: seat_off_fraction
  peak_feet_vertical_force_bw: peak_feet_vertical_force_bw
  peak_hip_extensor_torque_nm_per_kg: peak_hip_extensor_torque_nm_per_kg
  peak_knee_extensor_torque_nm_per_kg: peak_knee_extensor_torque_nm_per_kg
  peak_trunk_flexion_deg: peak_trunk_flexion_deg
  # the knee's peak extensor moment, in time from seat-off (people: near seat-off)
  knee_peak_from_seat_off_s: >-
    peak_time("body.tau_knee") - seat_off_s if seat_off_s != None else None
  # the human ranges of issue 14, each on its own, for a rise that stood
  rise_time_in_range: stood_up and 1.2 <= rise_time_s <= 3.0
  seat_off_in_range: stood_up and seat_off_fraction != None and 0.20 <= seat_off_fraction <= 0.50
  feet_force_in_range: stood_up and 1.0 <= peak_feet_vertical_force_bw <= 1.6
  hip_in_range: stood_up and 0.5 <= peak_hip_extensor_torque_nm_per_kg <= 1.5
  knee_in_range: stood_up and 0.5 <= peak_knee_extensor_torque_nm_per_kg <= 1.5
  trunk_in_range: stood_up and 25.0 <= peak_trunk_flexion_deg <= 60.0
  knee_timing_in_range: >-
    stood_up and seat_off_s != None and abs(peak_time("body.tau_knee") - seat_off_s) <= 0.2
  human_like: >-
    stood_up and 1.2 <= rise_time_s <= 3.0 and seat_off_fraction != None
    and 0.20 <= seat_off_fraction <= 0.50 and 1.0 <= peak_feet_vertical_force_bw <= 1.6
    and 0.5 <= peak_hip_extensor_torque_nm_per_kg <= 1.5 and 0.5 <= peak_knee_extensor_torque_nm_per_kg <= 1.5
    and 25.0 <= peak_trunk_flexion_deg <= 60.0 and abs(peak_time("body.tau_knee") - seat_off_s) <= 0.2
success: outcome == "stood"
map:
  x: ankle_behind_knee_m
  y: seat_knee_fraction
  metrics: [success, human_like, rise_time_s, peak_trunk_flexion_deg, peak_knee_extensor_torque_nm_per_kg,
            peak_hip_extensor_torque_nm_per_kg, peak_feet_vertical_force_bw]
