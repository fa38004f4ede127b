"""What the controller estimates on line, each estimator an object updated once at the end of the tick.

* :mod:`~wbc_modes.control.estimation.estimators` — the protocol (``Estimator``), the tick's record the
  estimators read (``TickRecord``) and the collection the controller updates (``Estimators``, by name);
* :mod:`~wbc_modes.control.estimation.ground` — the ground under the feet (height, slope, roughness);
* :mod:`~wbc_modes.control.estimation.spring_adapt` — the plant's springs (eq. 1 of the module);
* :mod:`~wbc_modes.control.estimation.delay` — the loop's actuation delay;
* :mod:`~wbc_modes.control.estimation.observer` — the swing legs' disturbance observer;
* :mod:`~wbc_modes.control.estimation.flight_energy` — the reduced model's energy in flight;
* :mod:`~wbc_modes.control.estimation.contact_forces` — where the foot forces come from: the sensors, or the
  previous tick's joint torques (an estimator too).

Only the protocol is imported here; the estimators load from their modules (their compiled kernels with them).
"""

from .estimators import Estimator, Estimators, TickRecord

__all__ = ["Estimator", "Estimators", "TickRecord"]
