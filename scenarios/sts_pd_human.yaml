# The PD scenario with human actuation: unilateral feet and torque generators that the PD
# saturates at and whose activation dynamics it inverts (actuator_model 2, the subject's strength).
name: sts_pd_human
description: >-
  Sit-to-stand on unilateral (heel/toe) feet with torque generators, of the paper's subject (92 kg, 1.93 m, 45 cm chair): Exudyn body,
  PD baseline controller FMU at 1 kHz, force plate FMU at 100 Hz, no latency.
step_s: 0.001
duration_s: 4.0
seed: 0
components:
  body:
    native: body
    # Unilateral feet (a foot body with heel and toe contacts that can tip and slide); the torque
    # inputs are requests to the body's torque generators, which saturate and lag them.
    options: {foot_model: contact, actuator: generators}
    # Feet placed behind the knees before rising, as people do (knee flexed 112 deg, ankle about
    # 23 cm behind the knee): the CoM can then be brought over the feet before seat-off with a
    # moderate trunk lean. With the thighs flat and the shanks almost vertical (the default) the
    # CoM is far behind the heel and the QP law keeps the subject seated.
    parameters: {mass_kg: 92.0, height_m: 1.93, seat_height_m: 0.45, knee_angle_rad: 1.95, strength: 1.0}
  controller:
    fmu: builtin:pd_controller
    # the controller's own body model, and the seated start its reference is planned from
    options: {mass_kg: 92.0, height_m: 1.93, knee_angle_rad: 1.95}
    parameters: {actuator_model: 2, strength: 1.0}
    period_s: 0.001
  plate:
    fmu: builtin:forceplate
    period_s: 0.01
links:
  feedback:
    # The controller's model stands on a flat foot: it is given the shank's angle to the ground
    # (an inclinometer on the shank), not the ankle joint angle, which the foot's own rocking on
    # its heel and toe pads would make it read as a rotation of the whole body.
    from: [body.shank_angle, body.q_knee, body.q_hip, body.shank_angular_velocity, body.dq_knee, body.dq_hip]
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
