"""The smallest valid scenario of the command-line tests: an integrator feeding a gain.

``INTEGRATOR`` and ``GAIN`` stand for the paths of the test FMUs, put in by each test.
"""

CHAIN = """
step_s: 0.001
duration_s: 0.01
components:
  i: {fmu: "INTEGRATOR", inputs: {u: 1.0}}
  g: {fmu: "GAIN"}
links:
  chain: {from: i.y, to: g.u}
"""
