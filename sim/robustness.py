"""Recovery after a push (pure functions on logged signals, unit-tested on synthetic data).

A run has *recovered* from a push at the first time t_r ≥ t_push from which, for ``hold`` seconds,

* |⟨E − E^d⟩| ≤ ``energy_tol`` E^d and
* √⟨φ²⟩ ≤ ``pitch_tol_deg``,

with ⟨·⟩ the mean over the trailing window [max(t − ``window``, t_push), t] (post-push samples only).  The
window takes out the oscillation within a stride (the nominal pronk's |E − E^d| reaches 3 % within a
stance, its |φ| 1.6°); the thresholds are those of the issue (2 % of E^d, 1.5°).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from wbc_modes.errors import ParameterError

__all__ = ["ENERGY_TOL", "HOLD", "PITCH_TOL_DEG", "WINDOW", "recovery_time", "recovery_times"]

ENERGY_TOL = 0.02  # fraction of E^d
PITCH_TOL_DEG = 1.5  # [deg]
WINDOW = 0.3  # [s] about one stride
HOLD = 1.0  # [s]


def recovery_time(t: ArrayLike, E: ArrayLike, E_d: ArrayLike, pitch: ArrayLike, t_push: float,
                  t_end: float | None = None, *, energy_tol: float = ENERGY_TOL,
                  pitch_tol_deg: float = PITCH_TOL_DEG, window: float = WINDOW, hold: float = HOLD) -> float | None:
    """Time [s] from ``t_push`` until the run is back within the tolerances for ``hold`` s (module docstring).

    Args:
        t: Sample times [s] (increasing). E, E_d: Energy and its target [J]. pitch: φ [rad].
        t_push: Time of the push [s]. t_end: Last time considered [s] (default: the last sample; e.g. the
            next push).
        energy_tol: Relative energy tolerance. pitch_tol_deg: Pitch tolerance [deg].
        window: Averaging window [s]. hold: How long the tolerances must hold [s].

    Returns:
        t_r − t_push [s], or None if the tolerances are not met for ``hold`` s before ``t_end``.

    Raises:
        ParameterError: Arrays of different lengths, or non-positive tolerances / window / hold.
    """
    tt, e, ed, ph = (np.asarray(a, dtype=float) for a in (t, E, E_d, pitch))
    if not (tt.shape == e.shape == ed.shape == ph.shape) or tt.ndim != 1:
        raise ParameterError(f"t, E, E_d, pitch must be 1-D of one length, got {tt.shape}, {e.shape}, "
                             f"{ed.shape}, {ph.shape}")
    for name, v in (("energy_tol", energy_tol), ("pitch_tol_deg", pitch_tol_deg), ("window", window),
                    ("hold", hold)):
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(f"{name} must be > 0, got {v!r}")
    end = tt[-1] if t_end is None else float(t_end)
    sel = np.nonzero((tt >= t_push) & (tt <= end))[0]
    if sel.size == 0:
        return None
    tt, e, ed, ph = tt[sel], e[sel], ed[sel], ph[sel]
    rel = np.where(ed > 0, (e - ed) / np.where(ed > 0, ed, 1.0), np.inf)
    rel = np.where(np.isfinite(rel), rel, 1e9)
    ph2 = np.where(np.isfinite(ph), ph**2, 1e9)
    c_e = np.concatenate([[0.0], np.cumsum(rel)])
    c_p = np.concatenate([[0.0], np.cumsum(ph2)])
    k = np.arange(tt.size)
    s = np.searchsorted(tt, tt - window, side="left")
    n = k + 1 - s
    mean_e = (c_e[k + 1] - c_e[s]) / n
    rms_p = np.sqrt(np.maximum((c_p[k + 1] - c_p[s]) / n, 0.0))
    ok = (np.abs(mean_e) <= energy_tol) & (rms_p <= math.radians(pitch_tol_deg))
    # next_bad[k]: the first index >= k that is not ok (size if none)
    bad = np.where(~ok, k, tt.size)
    next_bad = np.minimum.accumulate(bad[::-1])[::-1]
    t_next = np.where(next_bad < tt.size, tt[np.minimum(next_bad, tt.size - 1)], np.inf)
    good = ok & (np.minimum(t_next, end) - tt >= hold - 1e-9) & (end - tt >= hold - 1e-9)
    idx = np.nonzero(good)[0]
    return float(tt[idx[0]] - t_push) if idx.size else None


def recovery_times(t: ArrayLike, E: ArrayLike, E_d: ArrayLike, pitch: ArrayLike, push_times: Sequence[float],
                   **kw: float) -> list[float | None]:
    """:func:`recovery_time` of each push, each one looked at until the next push (or the end)."""
    pts = sorted(float(p) for p in push_times)
    return [recovery_time(t, E, E_d, pitch, p, pts[i + 1] if i + 1 < len(pts) else None, **kw)
            for i, p in enumerate(pts)]
