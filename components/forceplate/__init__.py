"""The force plate under chair and subject: sensor model, FMU build and offline processing.

Modules: ``parameters`` (ports, parameters, build options), ``filter_design`` (the low-pass),
``model`` (the CasADi sampled chain), ``fmu`` (:func:`build_forceplate`, entry point
``forceplate``), ``offline`` (zero-phase processing and the NumPy reference chain).
See ``README.md`` in this folder for every parameter, unit and default.
"""

from components.forceplate.fmu import build_forceplate, forceplate_spec
from components.forceplate.parameters import BuildOptions

__all__ = ["BuildOptions", "build_forceplate", "forceplate_spec"]
