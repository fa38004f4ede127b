"""Compiled right-hand side of the reduced hybrid model for one state (numba, plain floats, no allocation).

One call of :func:`evaluate` gives everything the simulator needs at a state ``y = [x, z, φ, ẋ, ż, φ̇]``
in the current discrete mode:

* the feet: pinned ones from the mode, airborne ones at the attack configuration ``p_atk`` (eq. 15);
* the leg coordinates ``p = h(x_b)`` (eq. 5), their Jacobian ``H`` (eq. 6) and ``J_xp(p)`` (eq. 8);
* the spring forces ``f_k`` (eqs. 10–11) and, in stance, the mode controller's ``u_p`` (eqs. 16–18,
  the same maths as :class:`wbc_modes.control.mode_controller.ModeController` with the manifold's
  polynomial X(ξ, ξ̇), Ẋ(ξ, ξ̇) of eq. 13 evaluated inline);
* the trunk acceleration: eq. (7) with the contact legs' ``f_k + u_p`` (one leg: single support, both:
  double support / stance), eq. (9) in flight; and the GRF ``J_xp^{-T}(f_k + u_p)`` of eq. (8);
* the hybrid energy ``½ ẋ_b^T M_b ẋ_b + m g z + U_k(p)``.

All parameters live in one float array (:func:`pack`, layout below); the mode-dependent slots are
rewritten in place by :func:`set_mode` at each transition.  A test checks every output against
:class:`~wbc_modes.reduced.model.ReducedModel` and ``ModeController`` at random states, and the
simulator checks the controller once at construction (:func:`controller_mismatch`).
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from wbc_modes.reduced.model import ReducedModel

__all__ = ["N_OUT", "OUT", "controller_mismatch", "evaluate", "event_value", "pack", "record", "set_mode"]

Array = NDArray[np.float64]

# ---------------------------------------------------------------- parameter layout (float64 array)
_A, _M, _IB, _G, _KA, _KR, _R0 = 0, 1, 2, 3, 4, 5, 6  # Table I: a [m], m [kg], I_b [kg m²], g, k_α, k_r, r0
_CONTACT = 7  # 2 slots: foot on the ground (1.0) per leg
_STANCE = 9  # 1.0: mode controller on (both feet down and the state machine in stance)
_FEET = 10  # 4 slots: pinned feet [x_h, z_h, x_f, z_f] [m]
_PATK = 14  # 4 slots: attack configuration [α_h, r_h, α_f, r_f]
_ED = 18  # E^d [J]
_GAMMA = 19  # γ of eq. (17)
_MK, _MD, _AINV = 20, 29, 38  # M_b K, M_b D (3x3), A^{-1} (4x4), row-major
_XS, _RS, _MASTER, _NMONO, _NB = 54, 55, 56, 57, 58  # manifold: ξ, ξ̇ scales, master index, sizes
_HEADER = 64  # then coef (n_mono x 6), powers i, powers j (n_mono each), boundary θ, ρ (n_b each)

#: Slots of the output vector of :func:`evaluate`.
OUT = {"acc": slice(0, 3), "feet": slice(3, 7), "p": slice(7, 11), "f_k": slice(11, 15), "u_p": slice(15, 19),
       "grf": slice(19, 23), "energy": 23}
N_OUT = 24
_O_ACC, _O_FEET, _O_P, _O_FK, _O_U, _O_GRF, _O_E = 0, 3, 7, 11, 15, 19, 23

_jit = numba.njit(cache=True, fastmath=False, nogil=True)


def pack(model: ReducedModel, controller: Any) -> Array:
    """The parameter array of a model and a mode controller (its manifold's polynomial fit included).

    The manifold's fit (coefficients, monomial powers, normalisation and domain boundary) is read from
    :class:`~wbc_modes.modes.Eigenmanifold`'s attributes; :func:`controller_mismatch` guards the copy.
    """
    man = controller.manifold
    coef = np.asarray(man._coef, dtype=float)  # noqa: SLF001 - the fit X, Ẋ of eq. (13)
    pi, pj = (np.asarray(v, dtype=float) for v in man._powers)  # noqa: SLF001
    bth, brho = np.asarray(man._bound_th, dtype=float), np.asarray(man._bound_rho, dtype=float)  # noqa: SLF001
    n, nb = coef.shape[0], bth.shape[0]
    par = np.zeros(_HEADER + 8 * n + 2 * nb)
    p = model.params
    par[[_A, _M, _IB, _G, _KA, _KR, _R0]] = [p.a, p.m, p.I_b, p.g, p.k_alpha, p.k_r, p.r0]
    par[_GAMMA] = float(controller.gamma)
    par[_MK:_MK + 9] = (model.M_b @ np.asarray(controller.K, dtype=float)).ravel()
    par[_MD:_MD + 9] = (model.M_b @ np.asarray(controller.D, dtype=float)).ravel()
    par[_AINV:_AINV + 16] = np.linalg.inv(np.asarray(controller.A, dtype=float)).ravel()
    par[[_XS, _RS, _MASTER, _NMONO, _NB]] = [man._xi_scale, man._rate_scale, man.master, n, nb]  # noqa: SLF001
    h = _HEADER
    par[h:h + 6 * n] = coef.ravel()
    par[h + 6 * n:h + 7 * n], par[h + 7 * n:h + 8 * n] = pi, pj
    par[h + 8 * n:h + 8 * n + nb], par[h + 8 * n + nb:] = bth, brho
    par[_ED] = float(controller.energy_target)
    return par


def set_mode(par: Array, contact: NDArray[np.bool_], stance: bool, feet: Array, p_atk: Array, e_target: float) -> None:
    """Write the discrete mode into ``par`` in place."""
    par[_CONTACT] = 1.0 if contact[0] else 0.0
    par[_CONTACT + 1] = 1.0 if contact[1] else 0.0
    par[_STANCE] = 1.0 if stance else 0.0
    par[_FEET:_FEET + 4] = np.asarray(feet, dtype=float).ravel()
    par[_PATK:_PATK + 4] = p_atk
    par[_ED] = e_target


@_jit
def _manifold_state(xi: float, xi_dot: float, par: Array, S: Array) -> None:
    """(X, Ẋ)(ξ, ξ̇) of eq. (13) into S (6,): the polynomial fit, clamped onto the domain boundary."""
    n = int(par[_NMONO])
    nb = int(par[_NB])
    h = _HEADER
    u = xi / par[_XS]
    w = xi_dot / par[_RS]
    rho = math.hypot(u, w)
    rho_max = np.interp(math.atan2(w, u), par[h + 8 * n:h + 8 * n + nb], par[h + 8 * n + nb:h + 8 * n + 2 * nb])
    c = min(rho_max / max(rho, 1e-300), 1.0)
    uc, wc = u * c, w * c
    for k in range(6):
        S[k] = 0.0
    for m in range(n):
        mono = math.pow(uc, par[h + 6 * n + m]) * math.pow(wc, par[h + 7 * n + m])
        for k in range(6):
            S[k] += mono * par[h + 6 * m + k]
    master = int(par[_MASTER])
    S[master] = xi
    S[3 + master] = xi_dot


@_jit
def _solve3(S: Array, b: Array, x: Array) -> bool:
    """Solve the 3x3 system S x = b by Gaussian elimination with partial pivoting (S, b are overwritten)."""
    for col in range(3):
        piv = col
        for r in range(col + 1, 3):
            if abs(S[r, col]) > abs(S[piv, col]):
                piv = r
        if S[piv, col] == 0.0:
            return False
        if piv != col:
            for k in range(3):
                S[col, k], S[piv, k] = S[piv, k], S[col, k]
            b[col], b[piv] = b[piv], b[col]
        for r in range(col + 1, 3):
            f = S[r, col] / S[col, col]
            for k in range(col, 3):
                S[r, k] -= f * S[col, k]
            b[r] -= f * b[col]
    for r in range(2, -1, -1):
        acc = b[r]
        for k in range(r + 1, 3):
            acc -= S[r, k] * x[k]
        x[r] = acc / S[r, r]
    return True


@_jit
def _mode_controller(y: Array, par: Array, p: Array, Hm: Array, J: Array, u: Array) -> bool:
    """u_p of eqs. (16)–(18) into ``u`` (4,); False if H^T W^{-1} H is singular."""
    fx0, fz0, fx1, fz1 = par[_FEET], par[_FEET + 1], par[_FEET + 2], par[_FEET + 3]
    qr = np.empty(3)
    qr[0] = y[0] - 0.5 * (fx0 + fx1)  # x_b in the manifold frame (feet midpoint at the origin)
    qr[1] = y[1] - 0.5 * (fz0 + fz1)
    qr[2] = y[2] - 0.0
    S = np.empty(6)
    _manifold_state(qr[int(par[_MASTER])], y[3], par, S)  # ξ = π(x_b), ξ̇ = ẋ (as ModeController)
    m, ib, g = par[_M], par[_IB], par[_G]
    kin = 0.5 * (m * (y[3] * y[3] + y[4] * y[4]) + ib * (y[5] * y[5]))
    ka, kr, r0 = par[_KA], par[_KR], par[_R0]
    u_k = 0.5 * ka * (p[0] * p[0] + p[2] * p[2]) + 0.5 * kr * ((p[1] - r0) ** 2 + (p[3] - r0) ** 2)
    e_st = kin + m * g * qr[1] + u_k  # eq. (18)
    de = par[_ED] - e_st
    mxd = (m * S[3], m * S[4], ib * S[5])
    w = np.empty(3)
    for r in range(3):  # eq. (17): u_st = -M_b (K e + D ė), u_in = γ M_b Ẋ (E^d - E_st)
        acc = 0.0
        for k in range(3):
            acc += par[_MK + 3 * r + k] * (qr[k] - S[k]) + par[_MD + 3 * r + k] * (y[3 + k] - S[3 + k])
        w[r] = -acc + par[_GAMMA] * mxd[r] * de
    # eq. (16): u_p = W^{-1} H (H^T W^{-1} H)^{-1} w with W^{-1} = J^T A^{-1} J
    AJ = np.zeros((4, 4))  # A^{-1} J
    for r in range(4):
        for k in range(4):
            acc = 0.0
            for l in range(4):
                acc += par[_AINV + 4 * r + l] * J[l, k]
            AJ[r, k] = acc
    W = np.zeros((4, 4))  # W^{-1} = J^T A^{-1} J
    for r in range(4):
        for k in range(4):
            acc = 0.0
            for l in range(4):
                acc += J[l, r] * AJ[l, k]
            W[r, k] = acc
    G = np.zeros((4, 3))  # W^{-1} H
    for r in range(4):
        for k in range(3):
            acc = 0.0
            for l in range(4):
                acc += W[r, l] * Hm[l, k]
            G[r, k] = acc
    S3 = np.zeros((3, 3))
    for r in range(3):
        for k in range(3):
            acc = 0.0
            for l in range(4):
                acc += Hm[l, r] * G[l, k]
            S3[r, k] = acc
    lam = np.empty(3)
    if not _solve3(S3, w, lam):
        return False
    for r in range(4):
        u[r] = G[r, 0] * lam[0] + G[r, 1] * lam[1] + G[r, 2] * lam[2]
    return True


@_jit
def evaluate(y: Array, par: Array, out: Array) -> bool:
    """Everything at state ``y`` in the mode of ``par`` into ``out`` (:data:`OUT`); False if singular."""
    a = par[_A]
    c, s = math.cos(y[2]), math.sin(y[2])
    p = np.empty(4)
    Hm = np.zeros((4, 3))
    J = np.zeros((4, 4))
    for i in range(2):
        sg = -1.0 if i == 0 else 1.0
        if par[_CONTACT + i] > 0.5:
            fx, fz = par[_FEET + 2 * i], par[_FEET + 2 * i + 1]
        else:  # airborne: the foot of the leg held at p_atk
            hx, hz = (y[0] - a * c, y[1] - a * s) if i == 0 else (y[0] + a * c, y[1] + a * s)
            al, r = par[_PATK + 2 * i], par[_PATK + 2 * i + 1]
            fx, fz = hx + r * math.sin(al), hz + -r * math.cos(al)
        out[_O_FEET + 2 * i], out[_O_FEET + 2 * i + 1] = fx, fz
        sx = y[0] + sg * a * c - fx  # foot-to-hip vector, eq. (5) [m]
        sz = y[1] + sg * a * s - fz
        r2 = sx * sx + sz * sz
        r = math.sqrt(r2)
        al = -math.atan2(sx, sz)
        dsx, dsz = -sg * a * s, sg * a * c
        da_x, da_z = -sz / r2, sx / r2
        dr_x, dr_z = sx / r, sz / r
        k = 2 * i
        p[k], p[k + 1] = al, r
        Hm[k, 0], Hm[k, 1], Hm[k, 2] = da_x, da_z, da_x * dsx + da_z * dsz  # eq. (6)
        Hm[k + 1, 0], Hm[k + 1, 1], Hm[k + 1, 2] = dr_x, dr_z, dr_x * dsx + dr_z * dsz
        ca, sa = math.cos(al), math.sin(al)
        J[k, k], J[k, k + 1] = -r * ca, -sa  # eq. (8)
        J[k + 1, k], J[k + 1, k + 1] = -r * sa, ca
    ka, kr, r0 = par[_KA], par[_KR], par[_R0]
    fk = np.empty(4)
    fk[0], fk[1], fk[2], fk[3] = -ka * (p[0] - 0.0), -kr * (p[1] - r0), -ka * (p[2] - 0.0), -kr * (p[3] - r0)
    u = np.zeros(4)
    ok = True
    if par[_STANCE] > 0.5 and par[_CONTACT] > 0.5 and par[_CONTACT + 1] > 0.5:
        ok = _mode_controller(y, par, p, Hm, J, u)
    gen = np.empty(4)
    for k in range(4):
        gen[k] = (fk[k] + u[k]) * par[_CONTACT + k // 2]
    m, ib, g = par[_M], par[_IB], par[_G]
    minv = (1.0 / m, 1.0 / m, 1.0 / ib)
    if par[_CONTACT] > 0.5 or par[_CONTACT + 1] > 0.5:  # eq. (7) (one or both legs), GRF of eq. (8)
        for j in range(3):
            acc = 0.0
            for k in range(4):
                acc += Hm[k, j] * gen[k]
            out[_O_ACC + j] = (acc - (m * g if j == 1 else 0.0)) * minv[j]
        for k in (0, 2):
            a11, a12, a21, a22 = J[k, k], J[k, k + 1], J[k + 1, k], J[k + 1, k + 1]
            det = a11 * a22 - a12 * a21
            out[_O_GRF + k] = (a22 * gen[k] - a21 * gen[k + 1]) / det
            out[_O_GRF + k + 1] = (-a12 * gen[k] + a11 * gen[k + 1]) / det
    else:  # eq. (9): ballistic
        out[_O_ACC], out[_O_ACC + 1], out[_O_ACC + 2] = -0.0 * minv[0], -(m * g) * minv[1], -0.0 * minv[2]
        for k in range(4):
            out[_O_GRF + k] = 0.0
    for k in range(4):
        out[_O_P + k], out[_O_FK + k], out[_O_U + k] = p[k], fk[k], u[k]
    kin = 0.5 * (m * (y[3] * y[3] + y[4] * y[4]) + ib * (y[5] * y[5]))
    out[_O_E] = kin + m * g * y[1] + 0.5 * ka * (p[0] * p[0] + p[2] * p[2]) + 0.5 * kr * (
        (p[1] - r0) ** 2 + (p[3] - r0) ** 2)
    return ok


@_jit
def event_value(quantity: int, leg: int, offset: float, y: Array, par: Array, out: Array) -> float:
    """``quantity(y) - offset`` of one event (:class:`~sim.hybrid.events.Quantity`); ``out`` must hold
    :func:`evaluate` at ``y`` for the foot, force and length quantities."""
    if quantity == 0:
        v = y[1]
    elif quantity == 1:
        v = y[2]
    elif quantity == 2:
        v = out[_O_FEET + 2 * leg + 1]
    elif quantity == 3:
        sg = -1.0 if leg == 0 else 1.0
        v = y[4] + sg * par[_A] * math.cos(y[2]) * y[5]
    elif quantity == 4:
        v = out[_O_GRF + 2 * leg + 1]
    else:
        v = out[_O_P + 2 * leg + 1]
    return v - offset


def controller_mismatch(model: ReducedModel, controller: Any, par: Array) -> float:
    """Largest |u_p(kernel) - u_p(ModeController)| / (1 + |u_p|) over a few stance states near the mode."""
    work = par.copy()
    feet = model.default_feet
    worst = 0.0
    out = np.empty(N_OUT)
    x_eq = model.equilibrium()
    for dq, dv in (((0.02, 0.01, 0.05), (0.3, -0.2, 0.4)), ((-0.03, -0.005, -0.1), (-0.5, 0.1, -0.2))):
        q = x_eq + np.array(dq)
        v = np.array(dv)
        set_mode(work, np.array([True, True]), True, feet, np.zeros(4), float(controller.energy_target))
        evaluate(np.concatenate([q, v]), work, out)
        ref = np.asarray(controller(q, v, feet).u_p, dtype=float)
        worst = max(worst, float(np.max(np.abs(out[OUT["u_p"]] - ref) / (1.0 + np.abs(ref)))))
    return worst


@_jit
def record(t: float, y: Array, par: Array, phase: int, e_target: float, row: Array) -> None:
    """One history row (:data:`sim.hybrid.history.COLUMNS`) at ``(t, y)`` in the mode of ``par``."""
    row[0] = t
    for k in range(6):
        row[1 + k] = y[k]
    evaluate(y, par, row[7:31])
    row[31] = phase
    row[32] = par[_CONTACT]
    row[33] = par[_CONTACT + 1]
    row[34] = e_target
