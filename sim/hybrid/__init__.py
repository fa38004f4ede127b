"""The closed-loop hybrid simulator of the reduced model (paper §II-C, Fig. 2, §V; Fig. 8).

The model (:mod:`wbc_modes.reduced`) and the controllers (:mod:`wbc_modes.control`) live in the library;
this package integrates them through double support, single support and flight with located events.

* :mod:`sim.hybrid.simulator` — :class:`HybridSimulator`: phases, transitions, stepping;
* :mod:`sim.hybrid.events` — legs, phases, transition records and the event functions;
* :mod:`sim.hybrid.history` — recorded histories and the per-stride analysis.
"""

from __future__ import annotations

from .events import LEGS, PHASES, HybridEvent, TouchdownRecord
from .history import HybridHistory, Instant
from .simulator import HybridSimulator

__all__ = ["LEGS", "PHASES", "HybridEvent", "HybridHistory", "HybridSimulator", "Instant", "TouchdownRecord"]
