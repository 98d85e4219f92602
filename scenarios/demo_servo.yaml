# A mass-spring-damper under discrete PID position control: the smallest closed loop the
# framework runs. Try `cosim info` on it to see the loop delay, then add latency:
#   cosim run scenarios/demo_servo.yaml --set links.feedback.latency_s=0.02
name: demo_servo
description: mass-spring-damper under PID position control, with a delayed feedback link
step_s: 0.001
duration_s: 3.0
seed: 1
components:
  plant:
    fmu: builtin:demo_plant
    options: {mass_kg: 1.0, stiffness_n_per_m: 10.0, damping_n_s_per_m: 2.0}
  controller:
    fmu: builtin:demo_controller
    period_s: 0.002
    parameters: {setpoint: 0.1}
links:
  feedback:
    from: plant.*
    to: controller.*
    latency_s: 0.005
  command:
    from: controller.force
    to: plant.force
record:
  period_s: 0.002
  signals: [plant.*, controller.force]
