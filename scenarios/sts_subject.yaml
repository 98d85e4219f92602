# One subject on one chair, stated as a lab states them: height, BMI, seat height as a fraction
# of the knee height, the ankles' distance behind the knees. Everything else follows: the mass,
# the body's seated start, the controller's internal model. The population sweep varies the
# values (scenarios/sweep_population.yaml).
name: sts_subject
description: >-
  Sit-to-stand of one subject given by height, BMI, seat height (fraction of knee height) and
  foot placement: Exudyn body, QP controller FMU at 1 kHz, force plate FMU at 100 Hz.
step_s: 0.001
# long enough for a slow rise (up to 3 s after an onset near 0.4 s) and the 0.5 s standing
# hold, with time to show a standing posture that drifts
duration_s: 5.0
seed: 0
values:
  height_m: 1.75
  bmi: 24.0
  mass_kg: ${bmi * height_m ** 2}
  seat_knee_fraction: 1.0
  ankle_behind_knee_m: 0.10
components:
  body:
    native: body
    parameters: {mass_kg: $mass_kg, height_m: $height_m, seat_height_knee_fraction: $seat_knee_fraction,
                 ankle_behind_knee_m: $ankle_behind_knee_m}
  controller:
    fmu: builtin:qp_controller
    options: {mass_kg: $mass_kg, height_m: $height_m}  # the controller's internal model: the subject
    period_s: 0.001
  plate:
    fmu: builtin:forceplate
    period_s: 0.01
links:
  feedback:
    from: [body.q_ankle, body.q_knee, body.q_hip, body.dq_ankle, body.dq_knee, body.dq_hip]
    to: [controller.q_ankle, controller.q_knee, controller.q_hip, controller.dq_ankle, controller.dq_knee, controller.dq_hip]
  torques:
    from: controller.tau_*
    to: body.tau_*
  ground:
    from: body.ground_*
    to: plate.ground_*
  chair:
    from: [body.chair_fx, body.chair_fy, body.chair_mz]
    to: [plate.chair_fx, plate.chair_fy, plate.chair_mz]
record:
  period_s: 0.001
  signals: [body.*, controller.*, plate.*]
postprocess: components.sts.report:postprocess
