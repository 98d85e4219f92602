# The nominal rise (92 kg, 1.93 m, 45 cm chair) with sensing as a person has it: the legs' joint
# angles and velocities from proprioception, the trunk from the vestibular system, each channel
# with its own delay, and the QP's state predictor compensating one estimate.
#
# Delays (onset latencies of the responses in the ankle extensors, the fastest closed loop each
# channel gives the legs):
# * proprioception, 40 ms: the soleus short-latency stretch reflex starts 42 +/- 3 ms after an
#   ankle stretch (Sinkjaer, Andersen & Larsen 1996, J Neurophysiol 76:1112-1120); its long-
#   latency components peak at ~85 and ~115 ms (Sinkjaer et al. 1999, Clin Neurophysiol
#   110:951-959).
# * vestibular, 55 ms: galvanic vestibular stimulation evokes a short-latency response in the
#   standing soleus at 54 ms on average and a medium-latency one at 112 ms (Cunha et al. 2014,
#   Braz J Otorhinolaryngol 80:48-53). `--set links.vestibular.latency_s=0.11` takes the later one.
# The controller's inputs are joint angles, so the trunk's channel is the hip's (q_hip, dq_hip:
# the HAT against the thigh): a stand-in for the trunk's orientation in space, which a person
# combines from both channels. The force plate is not a channel: the QP law does not read it.
name: sts_sensing_human
description: >-
  Nominal sit-to-stand with per-signal sensing delays (legs 40 ms by proprioception, trunk/hip
  55 ms by the vestibular system), QP with its state predictor compensating 55 ms.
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
    # one estimate for every channel (the predictor integrates from one instant): the longer,
    # vestibular delay; the legs' channel is then predicted 15 ms too far. Measured on this
    # scenario: estimate 0 does not stand (invalid), 40 ms stands with a 1.56 N.m/kg hip
    # extensor peak (out of range), 55 ms stands with every metric in range.
    options: {mass_kg: $mass_kg, height_m: $height_m, max_latency_compensation_s: 0.2}
    parameters: {latency_compensation_s: 0.055}
    period_s: 0.001
  plate:
    fmu: builtin:forceplate
    period_s: 0.01
links:
  proprioception:
    from: [body.q_ankle, body.q_knee, body.dq_ankle, body.dq_knee]
    to: [controller.q_ankle, controller.q_knee, controller.dq_ankle, controller.dq_knee]
    latency_s: 0.04
  vestibular:
    from: [body.q_hip, body.dq_hip]
    to: [controller.q_hip, controller.dq_hip]
    latency_s: 0.055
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
