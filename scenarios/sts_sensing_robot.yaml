# The nominal rise with sensing as a humanoid robot has it: joint encoders sampled at 1 kHz and
# sent over a field bus with a few milliseconds of latency and jitter, the QP at 1 kHz with its
# state predictor compensating the mean delay.
#
# * Encoders: 17-bit absolute (131,072 counts per turn, 4.79e-5 rad), a common resolution of
#   servo drives' motor-side and joint-side encoders; the velocity is the backward difference
#   of two readings 1 ms apart, a multiple of 4.79e-5 rad / 1 ms = 0.0479 rad/s.
# * Bus: EtherCAT and ROS 2 control loops run at 1 kHz with 1-10 ms between a reading and the
#   command it produces; here 3 ms of latency and up to 2 ms of jitter (uniform over whole
#   base steps: 0, 1 or 2 ms extra per sample, the newest sample that has arrived is used).
# Angles and velocities are two links (two quantisation steps), so their jitter is drawn
# independently, as for two bus frames.
name: sts_sensing_robot
description: >-
  Nominal sit-to-stand with robot-like sensing: 17-bit encoders at 1 kHz, 3 ms bus latency and
  0-2 ms jitter, QP at 1 kHz with its state predictor compensating 4 ms.
step_s: 0.001
duration_s: 4.0
seed: 0
values: {mass_kg: 92.0, height_m: 1.93, seat_height_m: 0.45, knee_angle_rad: 1.95}
components:
  body:
    native: body
    parameters: {mass_kg: $mass_kg, height_m: $height_m, seat_height_m: $seat_height_m, knee_angle_rad: $knee_angle_rad}
  controller:
    fmu: builtin:qp_controller
    # the mean delay: 3 ms of latency plus 1 ms of mean jitter
    options: {mass_kg: $mass_kg, height_m: $height_m, max_latency_compensation_s: 0.02}
    parameters: {latency_compensation_s: 0.004}
    period_s: 0.001
  plate:
    fmu: builtin:forceplate
    period_s: 0.01
links:
  encoders:
    from: [body.q_ankle, body.q_knee, body.q_hip]
    to: [controller.q_ankle, controller.q_knee, controller.q_hip]
    latency_s: 0.003
    jitter_s: 0.002
    quantization: 4.7936899621426287e-05
  encoder_rates:
    from: [body.dq_ankle, body.dq_knee, body.dq_hip]
    to: [controller.dq_ankle, controller.dq_knee, controller.dq_hip]
    latency_s: 0.003
    jitter_s: 0.002
    quantization: 0.047936899621426287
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
