"""The units a design file declares, read from its ``[design] units`` string by one stated rule.

The workbench never converts (``spec/schema.py``): it only names, beside each printed quantity, the
unit the file declared. The string is free text, so the rule is stated and tested:

* the **mass** unit is the word before ``(mass)`` ("beam: g (mass), …" → g); else ``kg`` when the
  string names ``kg`` or says ``SI``;
* the **torque** unit is the word before ``(torque)``; else the first of ``lb·in``, ``oz·in``,
  ``N·m`` the string names; else ``N·m`` when it says ``SI``.

What the string does not settle is printed as "the file's mass unit" / "the file's torque unit":
never a guess from another quantity's unit (the single-mass file's "motor: lb·in" once made its
payload print in lb though its beam is in grams).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["DeclaredUnits", "declared_units"]

_TORQUES = ("lb·in", "oz·in", "N·m")


@dataclass(frozen=True)
class DeclaredUnits:
    """The mass and torque units a file declares (None: not settled by its ``units`` string)."""

    mass: str | None
    torque: str | None

    def mass_label(self) -> str:
        return self.mass or "the file's mass unit"

    def torque_label(self) -> str:
        return self.torque or "the file's torque unit"


def declared_units(units: str | None) -> DeclaredUnits:
    """The units of a ``[design] units`` string, by the module's rule."""
    text = units or ""
    si = re.search(r"\bSI\b", text) is not None
    m = re.search(r"([^\s,;:()]+)\s*\(mass\)", text)
    mass = m.group(1) if m else ("kg" if si or re.search(r"\bkg\b", text) else None)
    t = re.search(r"([^\s,;:()]+)\s*\(torque\)", text)
    torque = t.group(1) if t else next((u for u in _TORQUES if u in text), "N·m" if si else None)
    return DeclaredUnits(mass, torque)
