"""Pure physics of the dry clutch: the one place where the equations live.

Overview
--------
Every equation of the engagement model of Watson et al. ("Dynamic modeling and wear-based
remaining useful life prediction of high power clutch systems", eqs. 1-15) is written here
once, as a small numba-compiled scalar function with no state, no randomness and no I/O.
Both integrators call these same functions:

* the fast compiled kernel (:mod:`wearfilter.clutch.kernel`), and
* the reference solution (:func:`wearfilter.clutch.simulate_engagement_reference`), a hybrid
  loop of ``scipy.integrate.solve_ivp`` segments between mode switches,

so the two paths cannot drift apart.  Parameters arrive as a float64 vector ``p`` built by
:meth:`wearfilter.clutch.ClutchParams.to_vector`; the integer constants below name its
entries (``p[I1]`` is the input-side inertia, and so on).  All quantities are SI.

Equations (numbers refer to the paper)::

    kinetic torque, all interfaces    T_kf = N_if (2/3) R F_n mu_k                   (1)
    static capacity                   T_sf = N_if (2/3) R F_n mu_s
    unlocked drivetrain               I1 w1' + b1 w1 = T_in - T_cl                   (2)
                                      I2 w2' + b2 w2 = T_cl - T_load                 (3)
    locked drivetrain                 (I1 + I2) w' = T_in - (b1 + b2) w - T_load     (4)
    torque held by a locked clutch    T_f = [I2 (T_in - b1 w) + I1 (b2 w + T_load)] / (I1 + I2)
    valve flow (supply / return)      q = +-C_d A_o sqrt(2 |dp| / rho)               (5, 6)
    chamber pressure                  p2' = beta / (V0 + A x) (q - A x')             (7)
    piston before contact             m x'' = A p2 - F_s(x) - c x'                   (8)
    normal force after contact        F_n = A p2 - F_s(gap)                          (9)
    heat generated while slipping     q_gen = T_cl (w1 - w2)   (or eq. 10's form)    (10)
    disengaged convection             Q = m_air c_air (1 - exp(-h P_w L/(m_air c_air))) (T - T_in)
                                                                                  (11-13)
    engaged convection                Q = h A_cyl (T - T_in)                         (14)
    plate temperature                 m_pl c_pl T' = q_gen - Q                       (12, 15)

The orifice square root is regularised near zero pressure difference as in Simscape's
orifice blocks, ``sqrt(|dp|) sign(dp) -> dp / (dp^2 + p_cr^2)^(1/4)``, so its derivative stays
finite (the pure square root stalls implicit solvers once the piston stops at contact).

The recommended import is::

    from wearfilter.clutch import physics as cp
"""

from __future__ import annotations

import math

import numba

__all__ = [
    "N_PARAMS",
    "orifice_flow",
    "orifice_flow_dp",
    "valve_flow",
    "valve_flow_dp",
    "spring_force",
    "pressure_rate",
    "piston_accel",
    "normal_force",
    "kinetic_torque",
    "static_capacity",
    "locked_torque",
    "pi_torque",
    "pi_integrator_rate",
    "conductance",
    "valve_opening",
]

# ---------------------------------------------------------------------------------------------
# Indices into the parameter vector (see ClutchParams.to_vector).
I1, I2, B1, B2, MU_K, MU_S, R_EFF_TOTAL = 0, 1, 2, 3, 4, 5, 6  # R_EFF_TOTAL = N_if (2/3) R
KP, KI, TIN_MAX = 7, 8, 9
P_S, P_R, C_D, RHO, BETA, V0, AREA, M_P, K_S, F_S0, C_P, AO_MAX, P_CR = range(10, 23)
M_CP_PLATE, G_DISENGAGED, G_ENGAGED, AW_TIME = 23, 24, 25, 26
N_PARAMS = 27

# Indices into the command vector (see EngagementCommand.to_vector).
C_OMEGA_REF, C_T_DELAY, C_T_RAMP, C_HOLD, C_T_RELEASE, C_T_AMB, C_T_LOAD, C_LOAD_DELAY = range(8)
C_MAX_SLIP, C_HEAT_KINETIC = 8, 9
N_COMMAND = 10

# The straight-line formulas are inlined into the compiled kernel at the numba IR level, the
# valve functions (branches over the spool position) are compiled once and called: this
# keeps the kernel's first compilation short.  Called from Python (the reference solver),
# they compile on first use in each process (no cache); the kernel compiles its own copies
# of them, without Python wrappers (``kernel._valve_flow`` and so on).
# The called ones use the kernel's error model (numpy: no zero-division checks).
_JIT = dict(cache=False, nogil=True, fastmath=False, inline="always")
_JIT_CALLED = dict(cache=False, nogil=True, fastmath=False, error_model="numpy")


# ------------------------------------------------------------------------------ hydraulics --
@numba.njit(**_JIT)
def orifice_flow(dp, coeff, p_cr):
    """Regularised turbulent orifice flow [m^3/s] for a pressure drop ``dp`` [Pa].

    ``coeff = C_d A_o sqrt(2/rho)`` [m^3/s/Pa^0.5]; ``p_cr`` [Pa] is the regularisation
    pressure.  Equals ``coeff sign(dp) sqrt(|dp|)`` for ``|dp| >> p_cr`` (eqs. 5-6).
    """
    return coeff * dp / math.sqrt(math.sqrt(dp * dp + p_cr * p_cr))


@numba.njit(**_JIT)
def orifice_flow_dp(dp, coeff, p_cr):
    """Derivative of :func:`orifice_flow` with respect to ``dp`` [m^3/s/Pa]."""
    s = dp * dp + p_cr * p_cr
    return coeff * (0.5 * dp * dp + p_cr * p_cr) / (s * math.sqrt(math.sqrt(s)))


@numba.njit(**_JIT_CALLED)
def valve_flow(p2, u, p):
    """Flow into the chamber [m^3/s] at chamber pressure ``p2`` [Pa] and spool opening ``u``.

    ``u`` in [-1, 1]: ``u > 0`` opens the supply line (eq. 5), ``u < 0`` the return line
    (eq. 6), ``u = 0`` closes both.
    """
    k = p[C_D] * p[AO_MAX] * math.sqrt(2.0 / p[RHO])
    if u > 0.0:
        return orifice_flow(p[P_S] - p2, u * k, p[P_CR])
    if u < 0.0:
        return -orifice_flow(p2 - p[P_R], -u * k, p[P_CR])
    return 0.0


@numba.njit(**_JIT_CALLED)
def valve_flow_dp(p2, u, p):
    """Derivative of :func:`valve_flow` with respect to the chamber pressure [m^3/s/Pa]."""
    k = p[C_D] * p[AO_MAX] * math.sqrt(2.0 / p[RHO])
    if u > 0.0:
        return -orifice_flow_dp(p[P_S] - p2, u * k, p[P_CR])
    if u < 0.0:
        return -orifice_flow_dp(p2 - p[P_R], -u * k, p[P_CR])
    return 0.0


@numba.njit(**_JIT)
def spring_force(x, p):
    """Return-spring force [N] at piston position ``x`` [m]: F_s = F_s0 + k_s x."""
    return p[F_S0] + p[K_S] * x


@numba.njit(**_JIT)
def pressure_rate(p2, x, v, q, p):
    """Chamber pressure rate [Pa/s], eq. 7: beta / (V0 + A x) (q - A v)."""
    return p[BETA] / (p[V0] + p[AREA] * x) * (q - p[AREA] * v)


@numba.njit(**_JIT)
def piston_accel(p2, x, v, p):
    """Piston acceleration [m/s^2] before contact, eq. 8 with viscous friction c."""
    return (p[AREA] * p2 - spring_force(x, p) - p[C_P] * v) / p[M_P]


@numba.njit(**_JIT)
def normal_force(p2, gap, p):
    """Clamping force [N] on the plate stack with the piston at contact, eq. 9 (>= 0)."""
    f = p[AREA] * p2 - spring_force(gap, p)
    return f if f > 0.0 else 0.0


# ------------------------------------------------------------------------------ drivetrain --
@numba.njit(**_JIT)
def kinetic_torque(fn, p):
    """Kinetic friction torque magnitude [N m] of the whole pack, eq. 1 times N_if."""
    return p[R_EFF_TOTAL] * fn * p[MU_K]


@numba.njit(**_JIT)
def static_capacity(fn, p):
    """Static friction capacity [N m] of the whole pack (eq. 1 with mu_s, times N_if)."""
    return p[R_EFF_TOTAL] * fn * p[MU_S]


@numba.njit(**_JIT)
def locked_torque(t_in, w, t_load, p):
    """Torque [N m] the clutch must transmit to stay locked at common speed ``w`` [rad/s].

    From eq. 4 and the driven-side balance I2 w' = T_f - b2 w - T_load:
    T_f = [I2 (T_in - b1 w) + I1 (b2 w + T_load)] / (I1 + I2).
    """
    return (p[I2] * (t_in - p[B1] * w) + p[I1] * (p[B2] * w + t_load)) / (p[I1] + p[I2])


@numba.njit(**_JIT)
def pi_torque(w1, z, w_ref, p):
    """PI input torque [N m]: returns ``(t_sat, t_raw)``.

    ``t_raw = Kp (w_ref - w1) + Ki z`` with ``z`` [rad] the integral state;
    ``t_sat`` clips it to [0, T_in_max] (the engine neither brakes nor exceeds its limit).
    """
    t = p[KP] * (w_ref - w1) + p[KI] * z
    if t > p[TIN_MAX]:
        return p[TIN_MAX], t
    if t < 0.0:
        return 0.0, t
    return t, t


@numba.njit(**_JIT)
def pi_integrator_rate(w1, w_ref, t_sat, t_raw, p):
    """dz/dt [rad/s] with back-calculation anti-windup.

    dz/dt = (w_ref - w1) + (t_sat - t_raw) / (Ki T_t): while the output is saturated the
    integrator tracks the limit with time constant T_t (``aw_time``) instead of winding up.
    Unlike conditional integration this keeps the right-hand side continuous, so the
    controller does not chatter on the saturation boundary.
    """
    return (w_ref - w1) + (t_sat - t_raw) / (p[KI] * p[AW_TIME])


# ----------------------------------------------------------------------------- thermal -----
@numba.njit(**_JIT)
def conductance(phase, p):
    """Convective conductance [W/K] of the pack for a regime ``phase``.

    Disengaged (phase 0 or 4): parallel-plate passages, eqs. 11-13, G = m_air c_air epsilon;
    otherwise (engaging, engaged, disengaging): cylinder in cross-flow, eq. 14, G = h A.
    """
    if phase == 0 or phase == 4:
        return p[G_DISENGAGED]
    return p[G_ENGAGED]


# ----------------------------------------------------------------------------- command -----
@numba.njit(**_JIT_CALLED)
def valve_opening(t, t_release, c):
    """Spool opening u(t) in [-1, 1] for the command vector ``c``.

    Closed until ``t_delay``, a linear ramp to fully open (supply) over ``t_ramp``, held
    until the release time ``t_release`` (``inf`` while not yet decided), then a linear ramp
    to fully open towards the return line over ``t_release_ramp``.
    """
    if t >= t_release:
        s = (t - t_release) / c[C_T_RELEASE]
        return -1.0 if s >= 1.0 else -s
    s = (t - c[C_T_DELAY]) / c[C_T_RAMP]
    if s <= 0.0:
        return 0.0
    return 1.0 if s >= 1.0 else s
