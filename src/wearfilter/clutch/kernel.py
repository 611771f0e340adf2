"""Fast integrator of one clutch engagement (numba, compiled once and cached).

Overview
--------
The equations are those of :mod:`wearfilter.clutch.physics`; this module only integrates them.

Scheme, per step of length ``h`` (nominal ``dt``, default :data:`DEFAULT_DT`, shortened to
land exactly on command break points such as the end of the valve ramp):

1. **Hydraulics** (chamber pressure, piston position and velocity) are stiff (oil-column
   mode near 1.9 kHz), so they are advanced with the L-stable, second-order Rosenbrock method
   ROS2 of Verwer et al. (1999) using the analytic 3x3 (free piston, solved in closed form)
   or 1x1 (piston on its stop or at contact) Jacobian.  With the piston held, the scalar
   pressure step is split into substeps until ROS2's embedded first-order error estimate is
   below :data:`PRESSURE_TOL` of the supply pressure: the approach of the chamber pressure to
   the supply pressure through the regularised orifice is the one place where a single step
   loses accuracy (see ``docs/physics.md``, "Numerical scheme").  Piston modes switch at
   events located by linear interpolation inside the step; the step is then split and
   re-integrated up to the event.
2. **Drivetrain and PI controller** are advanced with Heun's method (explicit, second order)
   in substeps that never straddle a piston mode switch, with the normal force linear over
   each hydraulic sub-interval (zero unless the piston is at contact, so the clutch slides
   under load exactly from contact on).  The friction torque direction is frozen within a
   substep; when the slip speed crosses zero the substep is split at the crossing and the
   lock condition |T_f| <= T_sf is checked (event-based stick-slip switch, no chattering).
   A locked clutch unlocks, again at a located event, when the torque it must hold exceeds
   its static capacity.
3. **Plate temperature** uses the trapezoidal rule with the exact slip heat of the substep.

Energies are accumulated with the trapezoidal rule on every substep so the work balance
closes to O(h^2).

Compilation: the entry point :func:`_simulate` is the only cached function; the helpers
(no Python wrappers) and the straight-line physics formulas (inlined) are compiled into it,
every argument has one type (float64 scalars, int64 modes, tuples of floats, float64
arrays), so a fresh install compiles once and a warm start loads one cache file.  The
parameter and command vectors travel as tuples of floats (by value): numba updates the
reference count of every array passed between compiled functions with atomic instructions,
so only the summary and a small scratch array are passed, twice per step.  Integer counters
start as ``np.int64`` values rather than integer literals (a literal's type is refined on a
later pass, so numba's type inference needs one pass more over the whole function to settle)
and the valve functions are the kernel's own compilations, without the Python wrappers of
the reference solver's copies: about 6 % less CPU time on a cold first call.

The recommended import is::

    from wearfilter.clutch import kernel as ck
"""

from __future__ import annotations

import math

import numba
import numpy as np

from wearfilter.clutch import physics as cp
from wearfilter.clutch.physics import (
    AREA,
    B1,
    B2,
    BETA,
    C_HEAT_KINETIC,
    C_HOLD,
    C_LOAD_DELAY,
    C_MAX_SLIP,
    C_OMEGA_REF,
    C_P,
    C_T_AMB,
    C_T_DELAY,
    C_T_LOAD,
    C_T_RAMP,
    C_T_RELEASE,
    F_S0,
    I1,
    I2,
    K_S,
    KI,
    M_CP_PLATE,
    M_P,
    P_R,
    P_S,
    V0,
)

__all__ = ["simulate_kernel", "DEFAULT_DT", "PRESSURE_TOL", "N_SUMMARY", "H_STOP", "H_FREE",
           "H_CONTACT"]

# Only the entry point is cached: the helpers are compiled into it (a fresh install compiles
# once, a warm start loads one cache file); none of them is called from Python.  The numpy
# error model (no zero-division checks: every divisor is positive or guarded) leaves the
# numbers unchanged and makes about 12 % less LLVM IR to optimise on a cold start.
_JIT = dict(cache=False, nogil=True, no_cpython_wrapper=True, no_cfunc_wrapper=True,
            error_model="numpy")
_JIT_ENTRY = dict(cache=True, nogil=True, error_model="numpy")
_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)  # ROS2 (Verwer et al. 1999), L-stable

#: default nominal step of the fast integrator [s]
DEFAULT_DT = 2e-3
#: local error allowed per pressure step with the piston held, relative to p_s [-]
PRESSURE_TOL = 1e-6
_MAX_SUB = np.int64(32)  # at most this many pressure substeps per step

# Summary vector layout -----------------------------------------------------------------------
S_CONTACT, S_LOCK, S_SLIP_ENERGY, S_SLIP_ANGLE, S_FN_ANGLE, S_PEAK_T, S_END_T = range(7)
S_E_IN, S_E_DAMP, S_E_LOAD, S_RELEASE, S_END_TIME, S_LOCKED_EVER, S_HEAT = range(7, 14)
S_DIS_SLIP_ENERGY, S_SLIP_TIME_LOADED, S_PEAK_POWER, S_N_STEPS, S_STATUS = range(14, 19)
N_SUMMARY = 19

# The drivetrain / thermal state travels as the tuple
# (w1, w2, z, temp, direction, locked, phase, t_rel, t_cl), all floats.

# Hydraulic modes
H_STOP, H_FREE, H_CONTACT = 0, 1, 2

# The kernel's own compilations of the valve functions: without the Python and C wrappers
# that the reference solver's copies (called from Python) need, so a cold start compiles less.
_valve_opening = numba.njit(**_JIT)(cp.valve_opening.py_func)
_valve_flow = numba.njit(**_JIT)(cp.valve_flow.py_func)
_valve_flow_dp = numba.njit(**_JIT)(cp.valve_flow_dp.py_func)


# ----------------------------------------------------------------------------- hydraulics ----
@numba.njit(**_JIT)
def _free_step(t, pr, x, v, h, t_rel, c, p):
    """One ROS2 step of the free-piston hydraulics (state p2, x, v); returns (p2, x, v).

    ROS2: ``M k1 = f(y)``, ``M k2 = f(y + h k1) - 2 k1``, ``y+ = y + h (3 k1 + k2) / 2`` with
    ``M = I - gamma h J``.  ``M`` has the sparsity of the analytic Jacobian (row 1 is
    ``x' = v``), so ``M k = b`` is solved in closed form by eliminating ``k_x``.
    """
    g = _GAMMA * h
    u = _valve_opening(t, t_rel, c)
    vol = p[V0] + p[AREA] * x
    j01 = -p[BETA] * p[AREA] / (vol * vol) * (_valve_flow(pr, u, p) - p[AREA] * v)
    j21 = -p[K_S] / p[M_P]
    a00 = 1.0 - g * p[BETA] / vol * _valve_flow_dp(pr, u, p)
    a01 = g * p[BETA] * p[AREA] / vol - g * j01 * g
    a10 = -g * p[AREA] / p[M_P]
    a11 = 1.0 + g * p[C_P] / p[M_P] - g * j21 * g
    det = a00 * a11 - a01 * a10
    k1p = k1x = k1v = 0.0
    for stage in range(2):
        ps, xs, vs = pr + h * k1p, x + h * k1x, v + h * k1v  # y, then y + h k1
        q = _valve_flow(ps, _valve_opening(t + stage * h, t_rel, c), p)
        bx = vs - 2.0 * k1x
        bp = cp.pressure_rate(ps, xs, vs, q, p) - 2.0 * k1p + g * j01 * bx
        bv = cp.piston_accel(ps, xs, vs, p) - 2.0 * k1v + g * j21 * bx
        kp = (bp * a11 - a01 * bv) / det
        kv = (a00 * bv - a10 * bp) / det
        kx = bx + g * kv
        if stage == 0:
            k1p, k1x, k1v = kp, kx, kv
    return (pr + h * (1.5 * k1p + 0.5 * kp), x + h * (1.5 * k1x + 0.5 * kx),
            v + h * (1.5 * k1v + 0.5 * kv))


@numba.njit(**_JIT)
def _hyd_try(t, pr, x, v, mode, h, t_rel, gap, c, p):
    """Trial step of the hydraulics in ``mode``.

    A held piston's pressure takes ``n`` equal ROS2 substeps: one, unless the embedded
    first-order error estimate ``h |k1 + k2| / 2`` of the full step exceeds
    ``PRESSURE_TOL p_s``; the local error scales as ``h^2``, so ``n = ceil(sqrt(err / tol))``.
    """
    if mode == H_FREE:
        return _free_step(t, pr, x, v, h, t_rel, c, p)
    pos = gap if mode == H_CONTACT else 0.0
    cf = p[BETA] / (p[V0] + p[AREA] * pos)
    tol = PRESSURE_TOL * p[P_S]
    n = np.int64(1)
    p_end = pr
    for attempt in range(2):
        hs = h / n
        p_end = pr
        for i in range(n):
            u0 = _valve_opening(t + i * hs, t_rel, c)
            m = 1.0 - _GAMMA * hs * cf * _valve_flow_dp(p_end, u0, p)
            k1 = 0.0
            for stage in range(2):  # k1 = f(p) / m, then k2 = (f(p + h k1) - 2 k1) / m
                us = u0 if stage == 0 else _valve_opening(t + (i + 1) * hs, t_rel, c)
                k = (cf * _valve_flow(p_end + hs * k1, us, p) - 2.0 * k1) / m
                if stage == 0:
                    k1 = k
            err = 0.5 * hs * math.fabs(k1 + k)
            p_end = p_end + hs * (1.5 * k1 + 0.5 * k)
        if attempt == 1 or err <= tol:
            break
        n = math.ceil(math.sqrt(err / tol))  # int64 (Python 3 semantics in numba)
        n = n if n < _MAX_SUB else _MAX_SUB
    return p_end, pos, 0.0


@numba.njit(**_JIT)
def _hyd_advance(t, pr, x, v, mode, h, t_rel, gap, c, p, seg):
    """Advance the hydraulics by ``h``, splitting the step at piston mode switches.

    A held piston lifts off its stop when ``A p2 > F_s0`` and the plates separate when
    ``A p2 < F_s(gap)``; the free piston makes contact at ``x = gap`` (plastic impact on the
    stack) and lands on its stop at ``x = 0``.  Each event is located by linear
    interpolation of its event function over the trial step, which is then redone up to it.

    Returns ``(p2, x, v, mode, contact_at, n)``: the state at ``t + h``, the offset of
    contact within the step (-1: none) and the number ``n`` (<= 4) of sub-intervals, whose
    rows in ``seg`` are (end offset, normal force at the start and at the end (zero unless
    the piston is at contact), piston mode during the sub-interval).
    """
    n = np.int64(0)
    tau = 0.0
    contact_at = -1.0
    while n < 4 and h - tau > 1e-15:
        rem = h - tau
        mode_in, fn_start = mode, cp.normal_force(pr, gap, p) if mode == H_CONTACT else 0.0
        p1, x1, v1 = _hyd_try(t + tau, pr, x, v, mode, rem, t_rel, gap, c, p)
        th, new_mode = -1.0, mode
        if n == 3:
            pass  # last sub-interval: no further split
        elif mode == H_STOP or mode == H_CONTACT:
            f = p[F_S0] if mode == H_STOP else cp.spring_force(gap, p)
            g0, g1 = p[AREA] * pr - f, p[AREA] * p1 - f
            if (mode == H_STOP and g1 > 0.0) or (mode == H_CONTACT and g1 < 0.0):
                th, new_mode = (g0 / (g0 - g1) if g0 * g1 < 0.0 else 0.0), H_FREE
        elif x1 >= gap:
            th, new_mode = ((gap - x) / (x1 - x) if x1 > x else 0.0), H_CONTACT
        elif x1 <= 0.0 and v1 < 0.0:
            th, new_mode = (x / (x - x1) if x > x1 else 0.0), H_STOP
        if th < 0.0:
            tau = h
            pr, x, v = p1, x1, v1
        else:  # redo the step up to the event, then switch
            hh = th * rem if th > 0.0 else 0.0
            if hh > 0.0:
                pr, _, _ = _hyd_try(t + tau, pr, x, v, mode, hh, t_rel, gap, c, p)
            tau += hh
            stack = new_mode == H_CONTACT or (new_mode == H_FREE and mode == H_CONTACT)
            x, v = (gap if stack else 0.0), 0.0
            if new_mode == H_CONTACT:
                contact_at = tau
            mode = new_mode
        seg[n, 0] = tau
        seg[n, 1] = fn_start
        seg[n, 2] = cp.normal_force(pr, gap, p) if mode_in == H_CONTACT else 0.0
        seg[n, 3] = mode_in
        n += 1
    return pr, x, v, mode, contact_at, n


# ----------------------------------------------------------------------------- drivetrain ----
@numba.njit(**_JIT)
def _slip_rhs(w1, w2, z, fn, direction, t_load, c, p):
    t_in, t_raw = cp.pi_torque(w1, z, c[C_OMEGA_REF], p)
    t_cl = direction * cp.kinetic_torque(fn, p)
    dw1 = (t_in - p[B1] * w1 - t_cl) / p[I1]
    dw2 = (t_cl - p[B2] * w2 - t_load) / p[I2]
    dz = cp.pi_integrator_rate(w1, c[C_OMEGA_REF], t_in, t_raw, p)
    return dw1, dw2, dz, t_in, t_cl


@numba.njit(**_JIT)
def _lock_rhs(w, z, t_load, c, p):
    t_in, t_raw = cp.pi_torque(w, z, c[C_OMEGA_REF], p)
    dw = (t_in - (p[B1] + p[B2]) * w - t_load) / (p[I1] + p[I2])
    dz = cp.pi_integrator_rate(w, c[C_OMEGA_REF], t_in, t_raw, p)
    return dw, dz, t_in


@numba.njit(**_JIT)
def _slip_substep(w1, w2, z, direction, t, tau, rem, fn_lin, loaded, tl_a, tl_b, c, p):
    """Heun substep while slipping from offset ``tau``, split where the slip speed crosses zero.

    The normal force is linear over the substep, ``fn_lin = (offset0, fn0, slope)``; the
    clutch slides under load (``loaded``) when the piston is at contact.  Returns
    ``(hh, crossed, w1, w2, z, fb, work)`` with ``work = (t_cl_b, slip energy, slip
    angle, fn x angle, input, damping and load work, loaded time, slip power at start)``.
    """
    o0, f0, slope = fn_lin
    fa, fb = f0 + slope * (tau - o0), f0 + slope * (tau + rem - o0)
    s0 = w1 - w2
    a1, a2, az, tin_a, tcl_a = _slip_rhs(w1, w2, z, fa, direction, tl_a, c, p)
    hh = rem
    crossed = False
    for attempt in range(2):  # the second pass redoes the step up to the slip reversal
        b1, b2, bz, _, _ = _slip_rhs(w1 + hh * a1, w2 + hh * a2, z + hh * az, fb, direction,
                                     tl_b, c, p)
        w1n, w2n = w1 + 0.5 * hh * (a1 + b1), w2 + 0.5 * hh * (a2 + b2)
        zn = z + 0.5 * hh * (az + bz)
        s1 = w1n - w2n
        if attempt == 1 or not (direction * s1 <= 0.0 and loaded):
            break
        crossed = True
        th = s0 / (s0 - s1) if s0 != s1 else 1.0
        hh = (0.0 if th < 0.0 else (1.0 if th > 1.0 else th)) * rem
        fb = f0 + slope * (tau + hh - o0)
        tl_b = _load_at(t + tau + hh, c)
    tin_b, _ = cp.pi_torque(w1n, zn, c[C_OMEGA_REF], p)
    tcl_b = direction * cp.kinetic_torque(fb, p)
    u = 1.0 if loaded else 0.0  # sliding under load only (not the free stroke)
    work = (tcl_b, 0.5 * hh * (tcl_a * s0 + tcl_b * s1),
            u * 0.5 * hh * (math.fabs(s0) + math.fabs(s1)),
            u * 0.5 * hh * (fa * math.fabs(s0) + fb * math.fabs(s1)),
            0.5 * hh * (tin_a * w1 + tin_b * w1n),
            0.5 * hh * (p[B1] * (w1 * w1 + w1n * w1n) + p[B2] * (w2 * w2 + w2n * w2n)),
            0.5 * hh * (tl_a * w2 + tl_b * w2n),
            u * hh,
            tcl_a * s0)
    return hh, crossed, w1n, w2n, zn, fb, work


@numba.njit(**_JIT)
def _lock_substep(w, z, tau, rem, t, fa, fb, tl_a, tl_b, c, p):
    """Heun substep while locked, split where the clutch breaks loose.

    Returns ``(hh, unlock, w, z, t_f, input work, damping work, load work)``.
    """
    a, az, tin_a = _lock_rhs(w, z, tl_a, c, p)
    tf_a = cp.locked_torque(tin_a, w, tl_a, p)
    g0 = math.fabs(tf_a) - cp.static_capacity(fa, p)
    hh = rem
    unlock = False
    for attempt in range(2):  # the second pass redoes the step up to the break-loose point
        b, bz, _ = _lock_rhs(w + hh * a, z + hh * az, tl_b, c, p)
        wn, zn = w + 0.5 * hh * (a + b), z + 0.5 * hh * (az + bz)
        tin_b, _ = cp.pi_torque(wn, zn, c[C_OMEGA_REF], p)
        tf_b = cp.locked_torque(tin_b, wn, tl_b, p)
        g1 = math.fabs(tf_b) - cp.static_capacity(fb, p)
        if attempt == 1 or g1 <= 0.0:
            break
        unlock = True
        th = g0 / (g0 - g1) if g0 < 0.0 else 0.0
        hh = (0.0 if th < 0.0 else (1.0 if th > 1.0 else th)) * rem
        tl_b = _load_at(t + tau + hh, c)
    return (hh, unlock, wn, zn, tf_b, 0.5 * hh * (tin_a * w + tin_b * wn),
            0.5 * hh * (p[B1] + p[B2]) * (w * w + wn * wn), 0.5 * hh * (tl_a * w + tl_b * wn))


@numba.njit(**_JIT)
def _load_at(t, c):
    return c[C_T_LOAD] if t >= c[C_LOAD_DELAY] else 0.0


@numba.njit(**_JIT)
def _drivetrain(y, t, h, seg, n, kinetic, c, p, summ):
    """Advance drivetrain, controller and plate temperature over [t, t + h] with events.

    ``y = (w1, w2, z, temp, direction, locked, phase, t_rel, t_cl)`` (floats); returns the
    new ``y`` and adds the step's work integrals, heat and first lock time to ``summ``.
    The plate temperature follows the trapezoidal rule with the substep's heat.
    """
    w1, w2, z, temp, direction, locked, phase, t_rel, tcl = y
    g = cp.conductance(phase, p)
    mcp = p[M_CP_PLATE]
    tau = 0.0
    j = np.int64(0)  # hydraulic sub-interval of the substep: substeps never straddle two
    for _ in range(12):
        while j < n - 1 and seg[j, 0] - tau <= 1e-15:
            j += 1
        rem = (h if j == n - 1 else seg[j, 0]) - tau
        if rem <= 1e-15:
            break
        lo = 0.0 if j == 0 else seg[j - 1, 0]
        span = seg[j, 0] - lo
        slope = (seg[j, 2] - seg[j, 1]) / span if span > 0.0 else 0.0
        fn_lin = (lo, seg[j, 1], slope)
        fa, fb = seg[j, 1] + slope * (tau - lo), seg[j, 1] + slope * (tau + rem - lo)
        loaded = seg[j, 3] == H_CONTACT
        tl_a, tl_b = _load_at(t + tau, c), _load_at(t + tau + rem, c)
        crossed = False
        if locked > 0.5:
            hh, unlock, w1, z, tcl, d_in, d_damp, d_load = _lock_substep(
                w1, z, tau, rem, t, fa, fb, tl_a, tl_b, c, p)
            w2 = w1
            q = 0.0
            if unlock:
                locked = 0.0
                direction = 1.0 if tcl >= 0.0 else -1.0
        else:
            hh, crossed, w1n, w2n, z, fb, wk = _slip_substep(w1, w2, z, direction, t, tau, rem,
                                                             fn_lin, loaded, tl_a, tl_b, c, p)
            tcl, e, d_in, d_damp, d_load = wk[0], wk[1], wk[4], wk[5], wk[6]
            summ[S_SLIP_ENERGY] += e
            summ[S_DIS_SLIP_ENERGY] += e if phase == 3.0 else 0.0
            summ[S_SLIP_ANGLE] += wk[2]
            summ[S_FN_ANGLE] += wk[3]
            summ[S_SLIP_TIME_LOADED] += wk[7]
            if wk[8] > summ[S_PEAK_POWER]:
                summ[S_PEAK_POWER] = wk[8]
            if not kinetic:
                q = e
            elif loaded:  # eq. 10 form: decrease of 1/2 (I1 w1^2 - I2 w2^2)
                q = 0.5 * (p[I1] * (w1 * w1 - w1n * w1n) - p[I2] * (w2 * w2 - w2n * w2n))
                q = q if q > 0.0 else 0.0
            else:
                q = 0.0
            summ[S_HEAT] += q
            w1, w2 = w1n, w2n
        summ[S_E_IN] += d_in
        summ[S_E_DAMP] += d_damp
        summ[S_E_LOAD] += d_load
        if hh > 0.0:
            temp = (temp + hh / mcp * (q / hh - g * (0.5 * temp - c[C_T_AMB]))) / (
                1.0 + 0.5 * hh * g / mcp)
        tau += hh
        if crossed:  # slip reached zero: lock if the static capacity holds the torque
            w = (p[I1] * w1 + p[I2] * w2) / (p[I1] + p[I2])
            tin_l, _ = cp.pi_torque(w, z, c[C_OMEGA_REF], p)
            tf = cp.locked_torque(tin_l, w, _load_at(t + tau, c), p)
            if math.fabs(tf) > cp.static_capacity(fb, p):
                direction = -direction
                continue
            locked, w1, w2, tcl = 1.0, w, w, tf
            if math.isnan(summ[S_LOCK]):
                summ[S_LOCK] = t + tau
                summ[S_LOCKED_EVER] = 1.0
                if phase == 1.0:
                    phase, t_rel = 2.0, t + tau + c[C_HOLD]
    return w1, w2, z, temp, direction, locked, phase, t_rel, tcl


# --------------------------------------------------------------------------- engagement ----
@numba.njit(**_JIT)
def _record(trace, i, t, y, pr, x, fn, c, p):
    w1, w2, z, temp, _, locked, phase, _, tcl = y
    tin, _ = cp.pi_torque(w1, z, c[C_OMEGA_REF], p)
    trace[i, 0] = t
    trace[i, 1] = w1
    trace[i, 2] = w2
    trace[i, 3] = tin
    trace[i, 4] = tcl if (locked > 0.5 or fn > 0.0) else 0.0
    trace[i, 5] = pr
    trace[i, 6] = x
    trace[i, 7] = fn
    trace[i, 8] = phase
    trace[i, 9] = locked
    trace[i, 10] = temp


@numba.njit(**_JIT_ENTRY)
def _simulate(p, c, gap, temp0, dt, t_max, rec, summ, trace, final, seg):
    """Simulate one engagement into ``summ`` (zeros), ``trace`` and ``final``; -> trace rows.

    ``seg`` (4, 4) is scratch space for the hydraulic sub-intervals of a step.
    """
    n_max = trace.shape[0]
    summ[S_CONTACT] = summ[S_LOCK] = summ[S_RELEASE] = np.nan
    # input at speed, driven side at rest, piston on its stop; the PI integrator is preset so
    # that T_in balances b1 w1
    y = (c[C_OMEGA_REF], 0.0, p[B1] * c[C_OMEGA_REF] / p[KI], temp0, 1.0, 0.0, 0.0, np.inf, 0.0)
    pr, x, v, hmode, fn = p[P_R], 0.0, 0.0, np.int64(H_STOP), 0.0
    kinetic = c[C_HEAT_KINETIC] > 0.5
    n_rec = np.int64(0)
    if rec:
        _record(trace, n_rec, 0.0, y, pr, x, fn, c, p)
        n_rec += 1
    t, n_steps, t_engaged = 0.0, np.int64(0), c[C_T_DELAY] + c[C_T_RAMP]
    while t < t_max:
        w1, w2, z, temp, direction, locked, phase, t_rel, tcl = y
        h = dt  # shortened to land on the next command break point
        for bp in (c[C_T_DELAY], t_engaged, t_rel, t_rel + c[C_T_RELEASE], c[C_LOAD_DELAY]):
            if bp > t + 1e-12 and bp < t + h:
                h = bp - t
        if phase == 0.0 and t + 1e-12 >= c[C_T_DELAY]:
            phase = 1.0
        pr, x, v, hmode, contact_at, n = _hyd_advance(t, pr, x, v, hmode, h, t_rel, gap, c, p,
                                                      seg)
        fn = cp.normal_force(pr, gap, p) if hmode == H_CONTACT else 0.0
        if contact_at >= 0.0 and math.isnan(summ[S_CONTACT]):
            summ[S_CONTACT] = t + contact_at
        w1, w2, z, temp, direction, locked, phase, t_rel, tcl = _drivetrain(
            (w1, w2, z, temp, direction, locked, phase, t_rel, tcl), t, h, seg, n, kinetic, c,
            p, summ)
        t += h
        n_steps += 1
        if temp > summ[S_PEAK_T]:
            summ[S_PEAK_T] = temp
        # regime: 1 engaging, 2 engaged, 3 disengaging, 4 disengaged again (done)
        if phase == 1.0 and t >= c[C_T_DELAY] + c[C_MAX_SLIP] and t_rel == np.inf:
            t_rel = t  # never locked: release anyway
        if (phase == 1.0 or phase == 2.0) and t + 1e-12 >= t_rel:
            phase = 3.0
            summ[S_RELEASE] = t_rel
        if phase == 3.0 and hmode == H_STOP and t >= t_rel + c[C_T_RELEASE]:
            phase = 4.0
        y = (w1, w2, z, temp, direction, locked, phase, t_rel, tcl)
        if rec and n_rec < n_max:
            _record(trace, n_rec, t, y, pr, x, fn, c, p)
            n_rec += 1
        if phase == 4.0:
            break
    summ[S_STATUS] = 0.0 if y[6] == 4.0 else 1.0  # 1: hit t_max
    if temp0 > summ[S_PEAK_T]:
        summ[S_PEAK_T] = temp0
    summ[S_END_T] = y[3]
    summ[S_END_TIME] = t
    summ[S_N_STEPS] = n_steps
    final[0], final[1], final[2], final[3], final[4], final[5] = y[0], y[1], y[2], pr, x, v
    return n_rec


def simulate_kernel(p, c, gap, temp0, dt, t_max, rec):
    """Simulate one engagement.

    Parameters
    ----------
    p : (N_PARAMS,) float64 ndarray
        Parameter vector (``ClutchParams.to_vector``).
    c : (N_COMMAND,) float64 ndarray
        Command vector (``EngagementCommand.to_vector``).
    gap : float
        Piston travel to contact [m].
    temp0 : float
        Plate temperature at the start [K].
    dt : float
        Nominal step [s].
    t_max : float
        Hard stop of the simulation [s].
    rec : bool
        Record the trace.

    Returns
    -------
    summary : (N_SUMMARY,) ndarray
    trace : (n, 11) ndarray
        Columns t, w1, w2, t_in, t_cl, p2, x, fn, phase, locked, plate_temp (empty if not rec).
    final : (6,) ndarray
        Final w1, w2 [rad/s], z [rad], p2 [Pa], x [m], v [m/s].
    """
    summ = np.zeros(N_SUMMARY)
    trace = np.empty((int(t_max / dt) + 16 if rec else 1, 11))
    final = np.empty(6)
    n = _simulate(tuple(p.tolist()), tuple(c.tolist()), float(gap), float(temp0), float(dt),
                  float(t_max), bool(rec), summ, trace, final, np.empty((4, 4)))
    return summ, trace[:n], final
