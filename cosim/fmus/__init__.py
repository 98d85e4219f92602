"""Build CasADi functions into FMI 2.0 Co-Simulation FMUs."""
