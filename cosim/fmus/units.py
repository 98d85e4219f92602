"""SI base-unit exponents of the FMI unit strings the builder accepts.

FMI 2.0 ``UnitDefinitions`` describe each unit by the exponents of the SI base units
(``kg, m, s, A, K, mol, cd``) and ``rad``. Importers use them to check that connected
variables agree, so every unit an FMU uses must be in this table.
"""

from __future__ import annotations

from types import MappingProxyType

# Exponents of kg, m, s, rad (the only base units mechanics needs here).
_TABLE = {
    "1": {},
    "m": {"m": 1},
    "m2": {"m": 2},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg.m2/s": {"kg": 1, "m": 2, "s": -1},
    "kg.m/s": {"kg": 1, "m": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "Hz": {"s": -1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "1/N": {"kg": -1, "m": -1, "s": 2},
    "1/m": {"m": -1},
    "W": {"kg": 1, "m": 2, "s": -3},
    "J": {"kg": 1, "m": 2, "s": -2},
}

#: FMI unit string -> {base unit: exponent}; ``""`` means dimensionless without a unit.
BASE_UNIT_EXPONENTS = MappingProxyType(_TABLE)


def check_unit(unit: str, port_name: str) -> None:
    """Raise ``ValueError`` naming ``port_name`` if ``unit`` is not in the table."""
    if unit == "" or unit in BASE_UNIT_EXPONENTS:
        return
    known = ", ".join(repr(u) for u in BASE_UNIT_EXPONENTS)
    raise ValueError(
        f"port {port_name!r}: unknown unit {unit!r}; known units are {known} "
        f"(or '' for dimensionless)"
    )
