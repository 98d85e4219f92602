# The main job: the paper's subject (92 kg, 1.93 m) rises from a 45 cm chair under the QP
# controller at 1 kHz, on a force plate sampled at 100 Hz, with no link latency.
name: sts_nominal
description: >-
  Sit-to-stand of the paper's subject (92 kg, 1.93 m, 45 cm chair): Exudyn body, hierarchical
  QP controller FMU at 1 kHz, force plate FMU at 100 Hz, no latency.
step_s: 0.001
duration_s: 4.0
seed: 0
# The subject and the chair, stated once: the body, the controller's internal model (and for the
# PD the seated start its path is planned from), the report and the prediction all read these.
values: {mass_kg: 92.0, height_m: 1.93, seat_height_m: 0.45, knee_angle_rad: 1.95}
components:
  body:
    native: body
    # Feet placed behind the knees before rising, as people do (knee flexed 112 deg, ankle about
    # 23 cm behind the knee): the CoM can then be brought over the feet before seat-off with a
    # moderate trunk lean. With the thighs flat and the shanks almost vertical (the default) the
    # CoM is far behind the heel and the QP law keeps the subject seated.
    parameters: {mass_kg: $mass_kg, height_m: $height_m, seat_height_m: $seat_height_m, knee_angle_rad: $knee_angle_rad}
  controller:
    fmu: builtin:qp_controller
    options: {mass_kg: $mass_kg, height_m: $height_m}  # the controller's own body model: the subject's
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
