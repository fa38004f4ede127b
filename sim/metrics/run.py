"""Run metrics from per-tick columns and the event list: speed, pitch, energy errors, torque ratios, QP
statistics, tick timings, motor work and cost of transport, stance durations, foot slip, baseline comparison.

Each function takes the rows to use (the caller selects the window, e.g. :func:`metrics_window`) and returns
summary entries; the expressions keep the robot scenario's summary bit for bit what it was before this module.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "BASELINE_KEYS",
    "MIN_COT_DISTANCE",
    "baseline_comparison",
    "energy_errors",
    "foot_slip",
    "max_abs_pitch_deg",
    "mean_speed",
    "metrics_window",
    "motor_work",
    "qp_statistics",
    "speed_between",
    "stance_duration_mean",
    "stance_durations",
    "tick_timings",
    "torque_ratios",
]

#: Cost of transport only over at least this distance [m] (``None`` below it).
MIN_COT_DISTANCE = 0.05
#: Keys of the baseline (no springs) summary copied into ``baseline_no_springs``.
BASELINE_KEYS = ("fell", "fall_reason", "mean_speed", "max_abs_pitch_deg", "energy_rms_error_rel",
                 "stance_motor_torque_rms", "qp_fallbacks", "motor_abs_work_J", "motor_positive_work_J",
                 "motor_work_per_distance_J_per_m", "cost_of_transport", "cost_of_transport_positive_work",
                 "cost_of_transport_stance", "cost_of_transport_swing", "cost_of_transport_flight",
                 "cost_of_transport_positive_work_joints", "cost_of_transport_positive_work_stance",
                 "cost_of_transport_positive_work_swing", "cost_of_transport_electrical",
                 "cost_of_transport_electrical_stance", "cost_of_transport_electrical_swing",
                 "cost_of_transport_electrical_flight", "swing_share")


# ---------------------------------------------------------------------------------------------- windows, speed
def metrics_window(t: ArrayLike, transient: float) -> NDArray[np.intp]:
    """Rows at or after ``transient`` [s], or every row if the run is shorter than ``2 transient``.

    Args:
        t: Tick times [s] (rows written so far).
        transient: Initial transient the metrics skip [s].
    """
    t = np.asarray(t)
    t_end = t[-1] if t.size else 0.0
    start = transient if t_end >= 2 * transient else 0.0
    return np.nonzero(t >= start)[0]


def mean_speed(t: ArrayLike, x: ArrayLike) -> float:
    """Average speed (x(T) − x(t₀)) / (T − t₀) [m/s] over the rows given (0 if T = t₀).

    Args:
        t: Times [s] (≥ 1 row).
        x: Positions [m], same rows.
    """
    t, x = np.asarray(t), np.asarray(x)
    T = t[-1] - t[0]
    return float((x[-1] - x[0]) / T) if T > 0 else 0.0


def speed_between(t: ArrayLike, x: ArrayLike, start: float, end: float) -> float | None:
    """Average speed [m/s] over the rows with ``start <= t <= end`` (``None``: fewer than 2 rows or no time).

    Args:
        t: Times [s].
        x: Positions [m], same rows.
        start, end: The interval [s].
    """
    t, x = np.asarray(t), np.asarray(x)
    sel = np.nonzero((t >= start) & (t <= end))[0]
    if sel.size > 1 and t[sel[-1]] > t[sel[0]]:
        return float((x[sel[-1]] - x[sel[0]]) / (t[sel[-1]] - t[sel[0]]))
    return None


def max_abs_pitch_deg(phi: ArrayLike) -> float:
    """max |φ| [deg] of pitch angles ``phi`` [rad]."""
    return float(np.degrees(np.max(np.abs(np.asarray(phi)))))


# ---------------------------------------------------------------------------------------------- energy, torques
def energy_errors(E: ArrayLike, E_d: ArrayLike, stance: ArrayLike) -> dict[str, float]:
    """Relative energy errors e = (E − E^d) / E^d: mean |e|, RMS e, and RMS e over the stance rows.

    Args:
        E: Energy [J] per row.
        E_d: Target energy [J] per row (≠ 0).
        stance: True on stance rows.

    Returns:
        ``energy_error_rel``, ``energy_rms_error_rel`` and, if a row is in stance, ``energy_rms_error_rel_stance``.
    """
    E, E_d, st = np.asarray(E), np.asarray(E_d), np.asarray(stance, dtype=bool)
    err = (E - E_d) / E_d
    out = {"energy_error_rel": float(np.mean(np.abs(err))), "energy_rms_error_rel": float(np.sqrt(np.mean(err**2)))}
    if np.any(st):
        out["energy_rms_error_rel_stance"] = float(np.sqrt(np.mean(err[st] ** 2)))
    return out


def torque_ratios(tau_motor: ArrayLike, tau_spring: ArrayLike, joint_mask: ArrayLike, u_p: ArrayLike,
                  f_k: ArrayLike, stance: ArrayLike) -> dict[str, float | None]:
    """Spring vs motor torques of the stance joints (Fig. 13) and ‖u_p‖ vs ‖f_k‖ in p space (eq. 16).

    Args:
        tau_motor, tau_spring: Joint torques per row (rows, n_j) [N m].
        joint_mask: True on the joints of stance legs (rows, n_j).
        u_p, f_k: Reduced-model actuation and spring forces per row (rows, 4) [N m, N, N m, N].
        stance: True on stance rows (rows,).

    Returns:
        Empty if no joint is ever in stance; else ``stance_motor_torque_rms``, ``stance_spring_torque_rms``
        [N m] (RMS over every stance joint sample), ``spring_to_motor_torque_rms`` (``None`` if the motors
        are 0) and ``u_p_to_spring_ratio`` (RMS ‖u_p‖ / RMS ‖f_k‖ over the stance rows; ``None`` if f_k = 0).
    """
    mask = np.asarray(joint_mask, dtype=bool)
    if not np.any(mask):
        return {}
    tm = np.asarray(tau_motor)[mask]
    tk = np.asarray(tau_spring)[mask]
    rm = float(np.sqrt(np.mean(tm**2)))
    rk = float(np.sqrt(np.mean(tk**2)))
    st = np.asarray(stance, dtype=bool)
    up = np.asarray(u_p)[st]
    fk = np.asarray(f_k)[st]
    nf = float(np.sqrt(np.mean(np.sum(fk**2, axis=1))))
    return {
        "stance_motor_torque_rms": rm,
        "stance_spring_torque_rms": rk,
        "spring_to_motor_torque_rms": rk / rm if rm > 0 else None,
        "u_p_to_spring_ratio": float(np.sqrt(np.mean(np.sum(up**2, axis=1)))) / nf if nf > 0 else None,
    }


# ---------------------------------------------------------------------------------------------- QP, timing
def qp_statistics(qp_ok: ArrayLike, solve_time: ArrayLike, stance: ArrayLike, n_solves: int,
                  saved_failures: Sequence[str] = ()) -> dict[str, Any]:
    """QP fallbacks over every row and solve times over the stance rows.

    Args:
        qp_ok: True where the QP solved and passed its checks (≥ 1 row).
        solve_time: QP wall time per row [s].
        stance: True on stance rows (the ticks that solve a QP).
        n_solves: The solver's count of solves.
        saved_failures: Paths of the saved failing problems.

    Returns:
        ``qp_fallbacks``, ``qp_fallback_fraction``, ``qp_solves``, ``qp_saved_failures`` and, if a row is in
        stance, ``qp_solve_time_mean_s``, ``qp_solve_time_max_s``.
    """
    fail = ~np.asarray(qp_ok, dtype=bool)
    out: dict[str, Any] = {"qp_fallbacks": int(fail.sum()), "qp_fallback_fraction": float(fail.sum() / fail.size),
                           "qp_solves": int(n_solves), "qp_saved_failures": [str(p) for p in saved_failures]}
    qt = np.asarray(solve_time)[np.asarray(stance, dtype=bool)]
    if qt.size:
        out["qp_solve_time_mean_s"] = float(qt.mean())
        out["qp_solve_time_max_s"] = float(qt.max())
    return out


def tick_timings(controller_time: ArrayLike, physics_time: ArrayLike) -> dict[str, float]:
    """Wall times per tick: the controller's mean and median, the physics step's median [s].

    Args:
        controller_time: The controller's tick time per row [s] (≥ 1 row).
        physics_time: Wall time of the physics step per row [s].
    """
    ct = np.asarray(controller_time)
    return {
        "controller_tick_time_mean_s": float(ct.mean()),
        "controller_tick_time_median_s": float(np.median(ct)),
        "physics_step_time_median_s": float(np.median(np.asarray(physics_time))),
    }


# ---------------------------------------------------------------------------------------------- work, CoT
def motor_work(x: ArrayLike, power: ArrayLike, abs_power: ArrayLike, abs_power_stance: ArrayLike, dt: float,
               weight: float) -> dict[str, float | None]:
    """Motor work and cost of transport over the rows given (the springs are passive and not counted).

    Args:
        x: Trunk x per row [m] (≥ 1 row); the distance is |x(T) − x(t₀)|.
        power: Motor mechanical power Σ τ q̇ per row [W].
        abs_power: Σ |τ q̇| per row [W].
        abs_power_stance: The stance legs' share of ``abs_power`` per row [W].
        dt: Tick [s].
        weight: m_total g [N].

    Returns:
        ``distance_m``, ``motor_positive_work_J`` (only positive power), ``motor_abs_work_J``,
        ``motor_abs_work_stance_J``, ``motor_abs_work_swing_J`` (stance + swing = abs), and over a distance >
        :data:`MIN_COT_DISTANCE`: ``motor_work_per_distance_J_per_m`` and ``cost_of_transport`` (abs work /
        (weight · distance)), ``cost_of_transport_positive_work``, ``_stance``, ``_swing``; below it the first
        two are ``None`` and the others absent.
    """
    x = np.asarray(x)
    dist = abs(x[-1] - x[0])
    work_pos = float(np.sum(np.maximum(np.asarray(power), 0.0)) * dt)
    work_abs = float(np.sum(np.asarray(abs_power)) * dt)
    work_st = float(np.sum(np.asarray(abs_power_stance)) * dt)
    out: dict[str, float | None] = {
        "distance_m": float(dist),
        "motor_positive_work_J": work_pos,
        "motor_abs_work_J": work_abs,
        "motor_abs_work_stance_J": work_st,
        "motor_abs_work_swing_J": work_abs - work_st,
    }
    if dist > MIN_COT_DISTANCE:
        out["motor_work_per_distance_J_per_m"] = work_abs / dist
        out["cost_of_transport"] = work_abs / (weight * dist)
        out["cost_of_transport_positive_work"] = work_pos / (weight * dist)
        out["cost_of_transport_stance"] = work_st / (weight * dist)
        out["cost_of_transport_swing"] = (work_abs - work_st) / (weight * dist)
    else:
        out["motor_work_per_distance_J_per_m"] = None
        out["cost_of_transport"] = None
    return out


# ---------------------------------------------------------------------------------------------- events
Event = tuple[float, str, tuple[str, ...]]


def stance_durations(events: Iterable[Event], t0: float) -> list[float]:
    """Durations [s] of the stances that touch down at or after ``t0``: the first later take-off − touch-down.

    Args:
        events: ``(t, kind, legs)`` with kind ``"touchdown"`` or ``"takeoff"``, in time order.
        t0: Start of the metrics window [s].
    """
    ev = list(events)
    tds = [e[0] for e in ev if e[1] == "touchdown"]
    tos = [e[0] for e in ev if e[1] == "takeoff"]
    durs = []
    for a in tds:
        later = [b for b in tos if b > a]
        if later and a >= t0:
            durs.append(later[0] - a)
    return durs


def stance_duration_mean(events: Iterable[Event], t0: float) -> dict[str, float]:
    """``stance_duration_mean_s`` over :func:`stance_durations` (empty if no stance ended)."""
    durs = stance_durations(events, t0)
    return {"stance_duration_mean_s": float(np.mean(durs))} if durs else {}


def foot_slip(slips: Iterable[tuple[float, float]], t0: float) -> dict[str, float]:
    """Mean and max horizontal travel of the stance feet from touch-down to take-off [mm].

    Args:
        slips: ``(take-off time [s], max stance-foot travel [m])`` per stance.
        t0: Only the stances that take off at or after ``t0`` [s].

    Returns:
        ``stance_foot_slip_mean_mm``, ``stance_foot_slip_max_mm`` (empty if none); the travel includes the
        foot sphere's rolling (r Δθ ≈ 5 mm × the shank's rotation in rad, so ≈ 4–5 mm is "no slip").
    """
    sl = [d for (tt, d) in slips if tt >= t0]
    if not sl:
        return {}
    return {"stance_foot_slip_mean_mm": float(1e3 * np.mean(sl)), "stance_foot_slip_max_mm": float(1e3 * np.max(sl))}


def baseline_comparison(elastic: Mapping[str, Any], baseline: Mapping[str, Any]) -> dict[str, Any]:
    """The baseline robot's (no springs) summary entries and its cost-of-transport ratios to the elastic one.

    Args:
        elastic: Summary of the elastic robot (``cost_of_transport``, ``cost_of_transport_stance``).
        baseline: Summary of the robot without springs run in lockstep.

    Returns:
        ``baseline_no_springs`` (:data:`BASELINE_KEYS` of ``baseline``, ``None`` if absent),
        ``cot_ratio_baseline_to_elastic``, ``stance_cot_ratio_baseline_to_elastic``,
        ``positive_cot_ratio_baseline_to_elastic`` (per-joint positive work) and
        ``electrical_cot_ratio_baseline_to_elastic`` and ``baseline_speed_ratio`` (the baseline's mean speed over the
        elastic one's) (``None`` unless both are non-zero numbers).
    """
    def ratio(key: str) -> float | None:
        e, b = elastic.get(key), baseline.get(key)
        return (b / e) if e and b else None

    return {
        "baseline_no_springs": {k: baseline.get(k) for k in BASELINE_KEYS},
        "cot_ratio_baseline_to_elastic": ratio("cost_of_transport"),
        "stance_cot_ratio_baseline_to_elastic": ratio("cost_of_transport_stance"),
        "positive_cot_ratio_baseline_to_elastic": ratio("cost_of_transport_positive_work_joints"),
        "electrical_cot_ratio_baseline_to_elastic": ratio("cost_of_transport_electrical"),
        "baseline_speed_ratio": ratio("mean_speed"),
    }
