"""Declarative description of a sampled CasADi FMU: what the builder turns into an ``.fmu``.

The model is a discrete-time step evaluated every ``sample_period_s`` inside ``fmi2DoStep``::

    step(x_k, u_k, p, t_k, w_k) -> (x_{k+1}, y_k)

with state ``x``, inputs ``u``, parameters ``p``, sample time ``t_k`` and, when
``noise_size > 0``, a vector ``w_k`` of independent standard-normal samples drawn by the
FMU's own seeded generator (parameter ``seed``). Outputs are held (zero-order hold) between
samples. An optional ``initial_state(p, u_0) -> x_0`` computes the state at initialisation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi


@dataclass(frozen=True)
class Port:
    """One scalar FMU variable: ``name``, SI ``unit`` (FMI unit string), ``start`` value."""

    name: str
    unit: str = ""
    start: float = 0.0
    description: str = ""


@dataclass(frozen=True)
class FmuSpec:
    """Everything the builder needs; the build is cached by a hash of all of it.

    Attributes
    ----------
    model_name : str
        FMI ``modelName`` and ``modelIdentifier`` (a C identifier).
    step : casadi.Function
        ``(x, u, p, t, w) -> (x_next, y)``; ``w`` may be omitted when ``noise_size == 0``.
        Input/output sizes must match ``states``, ``inputs``, ``parameters``, ``outputs``.
    inputs, outputs, parameters : tuple of Port
        Scalar ports in the order of the CasADi vectors ``u``, ``y`` and ``p``.
    states : tuple of Port
        The discrete state ``x`` (exposed as local variables; ``start`` is ``x_0`` when
        ``initial_state`` is None).
    sample_period_s : float
        Default of the tunable-at-initialisation parameter ``sample_period_s``.
    initial_state : casadi.Function or None
        ``(p, u) -> x_0``, evaluated at ``fmi2ExitInitializationMode``.
    noise_size : int
        Length of ``w``; adds the Integer parameter ``seed``.
    static_libraries : tuple of str
        Libraries shipped with the casadi wheel to link (e.g. ``"daqpstat"``).
    c_sources : tuple of (str, str)
        Extra C translation units ``(file name, text)`` compiled into the FMU with the same
        flags, e.g. the implementation of a ``casadi.external`` function that ``step``
        calls (the generated code only declares it). Part of the build hash.
    description : str
        FMI ``description``.
    parameter_checks : tuple of (str, casadi.Function)
        Validity rules of the parameters: each ``(message, check)`` with ``check(p) -> c``
        (a scalar) fails when ``c`` is not > 0. At ``fmi2ExitInitializationMode`` every
        failed rule is logged (``invalid parameters: message``) and the call returns
        ``fmi2Error``, before anything is evaluated with those parameters.
    extra : dict
        Free-form options, not part of equality. The builder reads ``extra["seed"]``
        (int, default 0) as the start value of the ``seed`` parameter.
    sample_period_fixed : bool
        True when ``step`` was discretised for ``sample_period_s`` (e.g. ``x + Ts*u``):
        the FMU then rejects any other value of the ``sample_period_s`` parameter at
        initialisation instead of silently running wrong dynamics.
    """

    model_name: str
    step: casadi.Function
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    parameters: tuple[Port, ...] = ()
    states: tuple[Port, ...] = ()
    sample_period_s: float = 1e-3
    initial_state: casadi.Function | None = None
    noise_size: int = 0
    static_libraries: tuple[str, ...] = ()
    description: str = ""
    extra: dict = field(default_factory=dict, compare=False, hash=False)
    sample_period_fixed: bool = False
    parameter_checks: tuple[tuple[str, casadi.Function], ...] = ()
    c_sources: tuple[tuple[str, str], ...] = ()
