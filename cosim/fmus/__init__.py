"""Build CasADi functions into FMI 2.0 Co-Simulation FMUs."""

from .builder import build_fmu, default_fmu_dir
from .spec import FmuSpec, Port

__all__ = ["build_fmu", "default_fmu_dir", "FmuSpec", "Port"]
