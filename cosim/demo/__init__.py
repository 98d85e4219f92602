"""The demo servo's own hooks: its summary metrics and the linear prediction of its stability.

The demo servo (``scenarios/demo_servo.yaml``: the FMUs ``builtin:demo_plant`` and
``builtin:demo_controller`` of :mod:`cosim.fmus.library`) is the smallest closed loop the
framework runs; these hooks know its model, so they live here rather than in the generic
sweep package.
"""
