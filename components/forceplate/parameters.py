"""The force plate's ports, parameters and build options: the one place they are defined.

The FMU (``fmu.py``), the CasADi step (``model.py``), the NumPy reference (``offline.py``), the
README and the tests all read these tuples, so a default changes in one line.

The plate measures three channels, the planar components of the wrench of the ground and the
chair on the subject (the paper's ``W_meas = W_gd->sbj + W_ch->sbj``, force positive upwards
under a standing subject): ``force_x``, ``force_y`` and ``moment_z`` about the plate origin.
"""

from __future__ import annotations

from dataclasses import dataclass

from cosim.fmus.spec import Port

#: Measured channels, in the order of every per-channel vector in this package.
CHANNELS: tuple[str, ...] = ("force_x", "force_y", "moment_z")
CHANNEL_UNITS: tuple[str, ...] = ("N", "N", "N.m")

INPUTS: tuple[Port, ...] = (
    Port("ground_fx", "N", 0.0, "ground force on the feet, x (anterior)"),
    Port("ground_fy", "N", 0.0, "ground force on the feet, y (up)"),
    Port("ground_mz", "N.m", 0.0, "ground moment on the feet about z, at O"),
    Port("chair_fx", "N", 0.0, "chair force on the subject, x"),
    Port("chair_fy", "N", 0.0, "chair force on the subject, y"),
    Port("chair_mz", "N.m", 0.0, "chair moment on the subject about z, at O"),
)

OUTPUTS: tuple[Port, ...] = (
    Port("force_x", "N", 0.0, "measured anteroposterior force on the subject"),
    Port("force_y", "N", 0.0, "measured vertical force on the subject"),
    Port("moment_z", "N.m", 0.0, "measured moment about z at the plate origin"),
    Port("moment_z_ankle", "N.m", 0.0, "measured moment about z at O (the paper's M_meas^O)"),
    Port("cop_x", "m", 0.0, "CoP on the ground plane y = 0, world x; 0 when not valid"),
    Port("cop_valid", "1", 0.0, "1 when force_y exceeds cop_min_force_y, else 0"),
)


def _per_channel(prefix: str, values: tuple[float, float, float], what: str) -> tuple[Port, ...]:
    return tuple(
        Port(f"{prefix}_{channel}", unit if prefix != "gain_error" else "1", value,
             f"{channel}: {what}")
        for channel, unit, value in zip(CHANNELS, CHANNEL_UNITS, values)
    )


# Defaults describe a large strain-gauge platform with a 16-bit converter: ranges of a few kN
# (the tared chair's weight takes part of them, see README), quanta of about 2 * range / 2**16.
PARAMETERS: tuple[Port, ...] = (
    *_per_channel("noise_std", (0.25, 0.25, 0.05), "standard deviation of the white noise"),
    *_per_channel("offset", (0.0, 0.0, 0.0), "residual offset after taring with the chair"),
    *_per_channel("gain_error", (0.0, 0.0, 0.0), "relative gain error (reading = (1 + e) true)"),
    *_per_channel("range", (2200.0, 4400.0, 1200.0), "saturation limit +/- (<= 0: none)"),
    *_per_channel("quantum", (0.05, 0.1, 0.02), "quantisation step (<= 0: none)"),
    Port("delay_samples", "1", 0.0,
         "transport delay in samples, rounded, clamped to [0, max_delay_samples]"),
    Port("plate_origin_x", "m", 0.0, "plate origin, world x"),
    Port("plate_origin_y", "m", 0.0, "plate origin, world y (below the top surface: < 0)"),
    Port("cop_min_force_y", "N", 20.0, "vertical force above which the CoP is valid"),
)

PARAMETER_DEFAULTS: dict[str, float] = {port.name: port.start for port in PARAMETERS}


@dataclass(frozen=True)
class BuildOptions:
    """What is fixed when the FMU is generated (the filter coefficients come from scipy).

    Attributes
    ----------
    sample_rate_hz : float
        Plate sampling rate; the FMU's ``sample_period_s`` is its inverse.
    cutoff_hz : float
        -3 dB frequency of the causal Butterworth low-pass filter.
    filter_order : int
        Butterworth order; 0 removes the filter.
    max_delay_samples : int
        Length of the shift register that realises ``delay_samples``.
    """

    sample_rate_hz: float = 100.0
    cutoff_hz: float = 5.0
    filter_order: int = 6
    max_delay_samples: int = 10

    def __post_init__(self) -> None:
        # Options may come from YAML or a command line as 6.0 or "100": normalise the types
        # so that equal option sets hash (and cache) equally.
        for name in ("sample_rate_hz", "cutoff_hz"):
            object.__setattr__(self, name, float(getattr(self, name)))
        for name in ("filter_order", "max_delay_samples"):
            value = float(getattr(self, name))
            if value != int(value):
                raise ValueError(f"{name} must be an integer, got {getattr(self, name)!r}")
            object.__setattr__(self, name, int(value))
        nyquist_hz = self.sample_rate_hz / 2.0
        if not self.sample_rate_hz > 0.0:
            raise ValueError(f"sample_rate_hz must be > 0, got {self.sample_rate_hz}")
        if self.filter_order < 0:
            raise ValueError(f"filter_order must be >= 0, got {self.filter_order}")
        if self.filter_order > 0 and not 0.0 < self.cutoff_hz < nyquist_hz:
            raise ValueError(
                f"cutoff_hz must lie in (0, {nyquist_hz}) Hz (the Nyquist frequency of "
                f"sample_rate_hz={self.sample_rate_hz}), got {self.cutoff_hz}"
            )
        if self.max_delay_samples < 0:
            raise ValueError(f"max_delay_samples must be >= 0, got {self.max_delay_samples}")

    @property
    def sample_period_s(self) -> float:
        return 1.0 / self.sample_rate_hz
