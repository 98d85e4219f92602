"""Sit-to-stand on top of the generic framework: outcome metrics, figures and the report.

``postprocess`` (in :mod:`components.sts.report`) is the hook a sit-to-stand scenario names
(``postprocess: components.sts.report:postprocess``); it expects the components to be named
``body``, ``controller`` and ``plate``.
"""
