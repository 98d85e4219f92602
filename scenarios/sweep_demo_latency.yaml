# Robustness of the demo servo to sampling and feedback latency: controller period x latency
# of the feedback link, with the linear prediction of the stability boundary drawn over the maps.
#   cosim sweep scenarios/sweep_demo_latency.yaml --out results/sweeps/demo_latency
#   cosim plot results/sweeps/demo_latency
name: demo_latency
description: demo servo, controller period x feedback latency
base: demo_servo.yaml
set:
  postprocess: cosim.demo.metrics:servo_summary
design: grid
seed: 7
timeout_s: 60
axes:
  period_s:
    # the controller FMU discretises its integrator at its own sample period: keep both equal
    key: [components.controller.period_s, components.controller.options.sample_period_s]
    values: [0.001, 0.002, 0.005, 0.01, 0.02]
    unit: s
  latency_s:
    key: links.feedback.latency_s
    values: [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    unit: s
metrics:
  final_error_m: final_error_m
  overshoot: overshoot
  stable: stable
  peak_force_n: peak_force_n
success: stable and abs(final_error_m) < 0.005
map:
  x: latency_s
  y: period_s
  metrics: [success, final_error_m, overshoot]
prediction:
  function: cosim.demo.prediction:servo_stability
  options: {period_axis: period_s, latency_axis: latency_s}
  compare: stable
