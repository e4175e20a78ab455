"""The classification of :mod:`dynamics.batch.engine` as a compiled per-point kernel (numba).

The same algorithm as the vectorised reference (:func:`dynamics.batch.trace.walk`,
:func:`dynamics.batch.trace.jump_end`, the start states and the topology of
:func:`dynamics.batch.engine._classify_chunk`), written for one point at a time in scalars and
compiled with numba: every point then takes exactly the steps it needs, with no array temporaries
and no masks over a chunk whose points finish at different times. ``tests/dynamics/test_batch.py``
holds the two equal (regions identical, fold frequencies to 1e-9 relative). Compiled functions are
cached on disk (``cache=True``); the first call of a fresh install compiles them (about 10–20 s,
printed by ``benchmarks/bench_population.py``).

The per-point coefficients are the moment-weighted Taylor series of :mod:`dynamics.batch.coefficients`
(``ce0, ce2`` for the even part, ``co1, co3`` for the odd part, one row per point) and
``par = (c1, c4, c7, E, beta, gamma, xi, b0, b1)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynamics.averaging.quasistatic import JUMP_OFFSET
from dynamics.batch import trace
from dynamics.batch.trace import FOLD_TOL, OMEGA_MAX, OMEGA_MIN, PULL_IN, UNFINISHED

__all__ = ["classify_points", "TOPOLOGY_LETTERS"]

Array = NDArray[np.float64]

#: Topology codes of :func:`classify_points`, as letters.
TOPOLOGY_LETTERS = "ABCD"

_P_C1, _P_C4, _P_C7, _P_E, _P_BETA, _P_GAMMA, _P_XI, _P_B0, _P_B1 = range(9)
(_H_MAX, _H_MIN, _MAX_STEPS, _MAX_FOLDS, _RTOL, _ATOL, _DECAY_TIMES, _SETTLED_RATE, _CAPTURE_ITERATIONS, _OFFSET,
 _CHORD_TOL, _WALK_TOL, _FIRST_STEP) = range(13)


def settings() -> Array:
    """The step and tolerance constants of :mod:`dynamics.batch.trace` as the kernel's `cfg` argument
    (passed at run time, so a change there never meets a stale compiled cache)."""
    return np.array([trace.H_MAX, trace.H_MIN, trace.MAX_STEPS, trace.MAX_FOLDS, trace.JUMP_RTOL, trace.JUMP_ATOL,
                     trace.JUMP_DECAY_TIMES, trace.JUMP_SETTLED_RATE, trace.CAPTURE_ITERATIONS, JUMP_OFFSET,
                     trace.FOLD_CHORD_TOL, trace.WALK_TOL, trace.CAPTURE_FIRST_STEP])


@njit(cache=True, inline="always")
def _horner2(coef: Array, x2: float) -> tuple[float, float]:
    val = 0.0
    der = 0.0
    for j in range(coef.shape[0] - 1, -1, -1):
        der = der * x2 + val
        val = val * x2 + coef[j]
    return val, der


@njit(cache=True, inline="always")
def _values(A: float, par: Array, ce0: Array, ce2: Array, co1: Array, co3: Array) -> tuple[float, float, float, float, float]:
    """(p0, p1, s0, s1, s2) at A, without the derivatives (the slow flow's rates need only these)."""
    c1, c4, c7, E, beta, gamma = par[_P_C1], par[_P_C4], par[_P_C7], par[_P_E], par[_P_BETA], par[_P_GAMMA]
    A2 = A * A
    fe0 = fe2 = fo1 = fo3 = 0.0
    for j in range(ce0.shape[0] - 1, -1, -1):
        fe0 = fe0 * A2 + ce0[j]
        fe2 = fe2 * A2 + ce2[j]
    for j in range(co1.shape[0] - 1, -1, -1):
        fo1 = fo1 * A2 + co1[j]
        fo3 = fo3 * A2 + co3[j]
    s = math.sqrt(1.0 - A2)
    i_s = 1.0 / s
    s3 = s * s * s
    t0 = i_s * i_s * i_s
    iD = t0 / ((1.0 + s) * (1.0 + s))
    t2 = (1.0 + 2.0 * s - s3) * iD
    t3 = (1.0 + 2.0 * s) * iD
    ge2 = c1 * fe2 + c7 * t2
    go1 = c1 * fo1 + c7 * t0
    go3 = c1 * fo3 + c7 * t3
    h = go1 - go3
    b2 = beta * beta
    p0 = E * beta * (2.0 * c4 + 4.0 * (c1 * fe0 + c7 * t0 - ge2))
    p1 = 4.0 * E * b2 * A * h
    s0 = 0.75 * gamma * A2 - 4.0 * E * (go1 + b2 * h)
    s1 = -4.0 * E * beta * (c4 + 2.0 * ge2) / A
    s2 = -4.0 * E * b2 * (go3 - h)
    return p0, p1, s0, s1, s2


@njit(cache=True, inline="always")
def _coefficients(A: float, par: Array, ce0: Array, ce2: Array, co1: Array, co3: Array) -> tuple[float, float, float, float, float, float, float, float, float, float]:
    """(p0, p1, s0, s1, s2) and their A-derivatives at A (drive_coefficients for one point)."""
    c1, c4, c7, E, beta, gamma = par[_P_C1], par[_P_C4], par[_P_C7], par[_P_E], par[_P_BETA], par[_P_GAMMA]
    A2 = A * A
    iA = 1.0 / A
    fe0, dfe0 = _horner2(ce0, A2)
    fe2, dfe2 = _horner2(ce2, A2)
    fo1, dfo1 = _horner2(co1, A2)
    fo3, dfo3 = _horner2(co3, A2)
    s = math.sqrt(1.0 - A2)
    i_s = 1.0 / s
    s3 = s * s * s
    D = s3 * (1.0 + s) ** 2
    iD = 1.0 / D
    t0 = i_s * i_s * i_s
    t2 = (1.0 + 2.0 * s - s3) * iD
    t3 = (1.0 + 2.0 * s) * iD
    ge0 = c1 * fe0 + c7 * t0
    ge2 = c1 * fe2 + c7 * t2
    go1 = c1 * fo1 + c7 * t0
    go3 = c1 * fo3 + c7 * t3
    h = go1 - go3
    b2 = beta * beta
    p0 = E * beta * (2.0 * c4 + 4.0 * (ge0 - ge2))
    p1 = 4.0 * E * b2 * A * h
    s0 = 0.75 * gamma * A2 - 4.0 * E * (go1 + b2 * h)
    s1 = -4.0 * E * beta * (c4 + 2.0 * ge2) * iA
    s2 = -4.0 * E * b2 * (go3 - h)
    dsdA = -A * i_s
    dD = s * s * (1.0 + s) * (3.0 + 5.0 * s)
    dt0 = -3.0 * t0 * i_s * dsdA
    dt2 = ((2.0 - 3.0 * s * s) - (1.0 + 2.0 * s - s3) * dD * iD) * iD * dsdA
    dt3 = (2.0 - (1.0 + 2.0 * s) * dD * iD) * iD * dsdA
    dge0 = c1 * 2.0 * A * dfe0 + c7 * dt0
    dge2 = c1 * 2.0 * A * dfe2 + c7 * dt2
    dgo1 = c1 * 2.0 * A * dfo1 + c7 * dt0
    dgo3 = c1 * 2.0 * A * dfo3 + c7 * dt3
    dh = dgo1 - dgo3
    dp0 = E * beta * 4.0 * (dge0 - dge2)
    dp1 = 4.0 * E * b2 * (h + A * dh)
    ds0 = 1.5 * gamma * A - 4.0 * E * (dgo1 + b2 * dh)
    ds1 = (-4.0 * E * beta * (2.0 * dge2) + 4.0 * E * beta * (c4 + 2.0 * ge2) * iA) * iA
    ds2 = -4.0 * E * b2 * (dgo3 - dh)
    return p0, p1, s0, s1, s2, dp0, dp1, ds0, ds1, ds2


@njit(cache=True, inline="always")
def _evaluate(A: float, th: float, par: Array, ce0: Array, ce2: Array, co1: Array, co3: Array) -> tuple[float, float, float, float, float, float]:
    """G, G_A, G_θ, σ_ss, the fold function D and the scale |p0| at (A, θ) (trace._evaluate)."""
    p0, p1, s0, s1, s2, dp0, dp1, ds0, ds1, ds2 = _coefficients(A, par, ce0, ce2, co1, co3)
    c = math.cos(th)
    s = math.sin(th)
    xi = par[_P_XI]
    w = p0 + p1 * c
    sig = s0 + c * (s1 + c * s2)
    Om = math.sqrt(max(1.0 + sig, 1e-300))
    q = 0.25 * xi * A / Om
    sig_A = ds0 + c * (ds1 + c * ds2)
    sig_c = s1 + 2.0 * s2 * c
    G = s * w + 0.5 * xi * A * Om
    G_A = s * (dp0 + dp1 * c) + 0.5 * xi * Om + q * sig_A
    G_t = c * w - s * s * p1 - q * s * sig_c
    Dfold = sig_A * G_t + s * sig_c * G_A
    return G, G_A, G_t, sig, Dfold, abs(p0) + 1e-300


@njit(cache=True)
def _project(A: float, th: float, iters: int, tol: float, par: Array, ce0: Array, ce2: Array, co1: Array,
             co3: Array) -> tuple[float, float, bool, float, float, float, float]:
    """Gauss–Newton onto G = 0, at most `iters` steps, none once |G| ≤ `tol` times its scale
    (trace._project): A, θ, converged, G_A, G_θ, σ, D."""
    G, GA, Gt, sig, Dfold, scale = _evaluate(A, th, par, ce0, ce2, co1, co3)
    for _ in range(iters):
        if abs(G) <= tol * scale:
            break
        n2 = GA * GA + Gt * Gt
        A = min(max(A - G * GA / n2, 1e-9), 1.0 - 1e-9)
        th = th - G * Gt / n2
        G, GA, Gt, sig, Dfold, scale = _evaluate(A, th, par, ce0, ce2, co1, co3)
    return A, th, abs(G) <= tol * scale, GA, Gt, sig, Dfold


@njit(cache=True)
def _steady_state_at(A: float, th: float, sigma: float, iters: int, first_step: float, par: Array, ce0: Array,
                     ce2: Array, co1: Array, co3: Array) -> tuple[float, float, bool, bool]:
    """Newton on (g1, σ_ss − σ) at fixed σ (trace.steady_state_at, given up after a first step longer
    than `first_step`): A, θ, converged, stable."""
    xi = par[_P_XI]
    Om = math.sqrt(1.0 + sigma)
    ok = False
    det = np.nan
    for k in range(iters):
        p0, p1, s0, s1, s2, dp0, dp1, ds0, ds1, ds2 = _coefficients(A, par, ce0, ce2, co1, co3)
        c = math.cos(th)
        s = math.sin(th)
        w = p0 + p1 * c
        g1 = s * w + 0.5 * xi * Om * A
        g2 = s0 + c * (s1 + c * s2) - sigma
        a11 = s * (dp0 + dp1 * c) + 0.5 * xi * Om
        a12 = c * w - s * s * p1
        a21 = ds0 + c * (ds1 + c * ds2)
        a22 = -s * (s1 + 2.0 * s2 * c)
        det = a11 * a22 - a12 * a21
        dA = (g1 * a22 - g2 * a12) / det
        dt = (a11 * g2 - a21 * g1) / det
        if k == 0 and not max(abs(dA), A * abs(dt)) <= first_step:
            return A, th, False, det < 0
        step = max(abs(dA) / 0.05, abs(dt) / 0.3)
        damp = 1.0 / step if step > 1.0 else 1.0
        A = min(max(A - damp * dA, 1e-12), 1.0 - 1e-12)
        th = th - damp * dt
        ok = (abs(dA) < 1e-14 * max(A, 1e-3)) and (abs(dt) < 1e-13)
        if ok or not math.isfinite(A):
            break
    return A, th, ok, det < 0


@njit(cache=True, inline="always")
def _sign(x: float) -> float:
    if x > 0:
        return 1.0
    if x < 0:
        return -1.0
    if x == 0:
        return 0.0
    return np.nan


@njit(cache=True)
def _refine_fold(A0: float, t0: float, A1: float, t1: float, par: Array, ce0: Array, ce2: Array, co1: Array,
                 co3: Array, tol: float) -> tuple[float, float, float]:
    """The fold inside a bracket between two curve points (trace._refine_folds): A, θ, Ω."""
    a, b = 0.0, 1.0
    Am, Tm, _, _, _, sm, fa = _project(A0, t0, 4, FOLD_TOL, par, ce0, ce2, co1, co3)
    fb = _project(A1, t1, 4, FOLD_TOL, par, ce0, ce2, co1, co3)[6]
    side = 0.0
    m_prev = -1.0
    for _ in range(40):
        if fb != fa:
            m = (a * fb - b * fa) / (fb - fa)
        else:
            m = 0.5 * (a + b)
        if not (m > a and m < b):
            m = 0.5 * (a + b)
        Am, Tm, _, _, _, sm, fm = _project(A0 + m * (A1 - A0), t0 + m * (t1 - t0), 4, FOLD_TOL, par, ce0, ce2,
                                               co1, co3)
        right = _sign(fm) == _sign(fb)
        if right and side == -1.0:
            fa = 0.5 * fa
        if (not right) and side == 1.0:
            fb = 0.5 * fb
        if right:
            b, fb = m, fm
            side = -1.0
        else:
            a, fa = m, fm
            side = 1.0
        if b - a < tol or fm == 0 or abs(m - m_prev) < tol:
            break
        m_prev = m
    return Am, Tm, math.sqrt(1.0 + sm)


@njit(cache=True)
def _walk(A0: float, th0: float, increasing: bool, sigma_lo: float, sigma_hi: float, a_lim: float, par: Array,
          ce0: Array, ce2: Array, co1: Array, co3: Array, fold: Array, cfg: Array) -> tuple[int, int, float]:
    """One walk (trace.walk); folds (A, θ, Ω) in walking order into `fold` (MAX_FOLDS, 3), NaN-padded.
    Returns the end reason, the number of folds met and the largest A."""
    h_max, h_min, max_folds, walk_tol = cfg[_H_MAX], cfg[_H_MIN], int(cfg[_MAX_FOLDS]), cfg[_WALK_TOL]
    brackets = np.empty((max_folds, 4))
    A, th = A0, th0
    _, _, _, GA, Gt, sig, Dn = _project(A, th, 0, walk_tol, par, ce0, ce2, co1, co3)
    tA, tt = Gt, -GA
    flip = (Dn > 0) != increasing
    if flip:
        tA, tt = -tA, -tt
    nrm = math.sqrt(tA * tA + tt * tt)
    tA, tt = tA / nrm, tt / nrm
    Dprev = -Dn if flip else Dn
    kA = kt = 0.0                                  # curvature of the curve, from the last two tangents
    h = 0.01
    max_A = A0
    nf = 0
    end = 0
    for _ in range(int(cfg[_MAX_STEPS])):
        Ap = min(max(A + h * tA + 0.5 * h * h * kA, 1e-9), 1.0 - 1e-9)
        tp = th + h * tt + 0.5 * h * h * kt
        An, thn, conv, GA, Gt, sg, Dn = _project(Ap, tp, 3, walk_tol, par, ce0, ce2, co1, co3)
        nA, nt = Gt, -GA
        nrm = math.sqrt(nA * nA + nt * nt)
        nA, nt = nA / nrm, nt / nrm
        dot = nA * tA + nt * tt
        sgn = -1.0 if dot < 0 else 1.0
        nA, nt = sgn * nA, sgn * nt
        moved = math.sqrt((An - A) ** 2 + (thn - th) ** 2)
        if not (conv and abs(dot) > 0.995 and moved < 1.5 * h and math.isfinite(An)):
            h *= 0.5
            if h < h_min:
                end = UNFINISHED
                break
            continue
        Dw = sgn * Dn
        if _sign(Dw) != _sign(Dprev):
            if nf < max_folds:
                brackets[nf, 0], brackets[nf, 1], brackets[nf, 2], brackets[nf, 3] = A, th, An, thn
            nf += 1
        kA, kt = (nA - tA) / moved, (nt - tt) / moved
        A, th, tA, tt, Dprev = An, thn, nA, nt, Dw
        max_A = max(max_A, An)
        h = min(1.5 * h, h_max)
        if An >= a_lim:
            end = PULL_IN
            max_A = a_lim
            break
        if sg >= sigma_hi:
            end = OMEGA_MAX
            break
        if sg <= sigma_lo:
            end = OMEGA_MIN
            break
    if end == 0:
        end = UNFINISHED
    fold[:, :] = np.nan
    for k in range(min(nf, max_folds)):
        fold[k, 0], fold[k, 1], fold[k, 2] = _refine_fold(brackets[k, 0], brackets[k, 1], brackets[k, 2],
                                                          brackets[k, 3], par, ce0, ce2, co1, co3,
                                                          cfg[_CHORD_TOL])
    return end, nf, max_A


@njit(cache=True, inline="always")
def _rates(p: float, q: float, sigma: float, inv_Om: float, par: Array, ce0: Array, ce2: Array, co1: Array,
           co3: Array) -> tuple[float, float]:
    """(p', q') of the drive slow flow at fixed σ, 1/Ω = `inv_Om` (trace._cartesian_rates)."""
    A = math.sqrt(p * p + q * q)
    iA = 1.0 / A
    c, s = p * iA, -q * iA
    p0, p1, s0, s1, s2 = _values(A, par, ce0, ce2, co1, co3)
    dA = -s * (p0 + p1 * c) * inv_Om - 0.5 * par[_P_XI] * A
    AdT = 0.5 * A * (s0 + c * (s1 + c * s2) - sigma) * inv_Om
    return dA * c - AdT * s, -dA * s - AdT * c


# Dormand–Prince 5(4) tableau (as in dynamics.batch.trace)
_A21 = 0.2
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_A71, _A73, _A74, _A75, _A76 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
_E1, _E3, _E4 = 35 / 384 - 5179 / 57600, 500 / 1113 - 7571 / 16695, 125 / 192 - 393 / 640
_E5, _E6, _E7 = -2187 / 6784 + 92097 / 339200, 11 / 84 - 187 / 2100, -1 / 40


@njit(cache=True)
def _captured(p: float, q: float, sigma: float, a_lim: float, par: Array, ce0: Array, ce2: Array, co1: Array,
              co3: Array, iters: int, first_step: float) -> bool:
    """trace._captured for one state."""
    A, th = math.hypot(p, q), math.atan2(-q, p)
    As, ts, ok, stable = _steady_state_at(A, th, sigma, iters, first_step, par, ce0, ce2, co1, co3)
    r = math.hypot(As * math.cos(ts) - p, -As * math.sin(ts) - q)
    return ok and stable and r <= 0.05 and As + 2.0 * r < a_lim


@njit(cache=True)
def _jump_pulls_in(A_f: float, th_f: float, sigma: float, a_lim: float, par: Array, ce0: Array, ce2: Array,
                   co1: Array, co3: Array, cfg: Array) -> bool:
    """trace.jump_end for one point: whether the jump reaches a_lim."""
    rtol, atol, settled_rate, iters = cfg[_RTOL], cfg[_ATOL], cfg[_SETTLED_RATE], int(cfg[_CAPTURE_ITERATIONS])
    first_step = cfg[_FIRST_STEP]
    y0, y1 = A_f * math.cos(th_f), -A_f * math.sin(th_f)
    t = 0.0
    h = 0.5
    t_end = cfg[_DECAY_TIMES] * 2.0 / par[_P_XI]
    iOm = 1.0 / math.sqrt(1.0 + sigma)
    k10, k11 = _rates(y0, y1, sigma, iOm, par, ce0, ce2, co1, co3)
    for step in range(200_000):
        k20, k21 = _rates(y0 + h * (_A21 * k10), y1 + h * (_A21 * k11), sigma, iOm, par, ce0, ce2, co1, co3)
        k30, k31 = _rates(y0 + h * (_A31 * k10 + _A32 * k20), y1 + h * (_A31 * k11 + _A32 * k21), sigma, iOm, par,
                          ce0, ce2, co1, co3)
        k40, k41 = _rates(y0 + h * (_A41 * k10 + _A42 * k20 + _A43 * k30),
                          y1 + h * (_A41 * k11 + _A42 * k21 + _A43 * k31), sigma, iOm, par, ce0, ce2, co1, co3)
        k50, k51 = _rates(y0 + h * (_A51 * k10 + _A52 * k20 + _A53 * k30 + _A54 * k40),
                          y1 + h * (_A51 * k11 + _A52 * k21 + _A53 * k31 + _A54 * k41), sigma, iOm, par,
                          ce0, ce2, co1, co3)
        k60, k61 = _rates(y0 + h * (_A61 * k10 + _A62 * k20 + _A63 * k30 + _A64 * k40 + _A65 * k50),
                          y1 + h * (_A61 * k11 + _A62 * k21 + _A63 * k31 + _A64 * k41 + _A65 * k51), sigma, iOm, par,
                          ce0, ce2, co1, co3)
        z0 = y0 + h * (_A71 * k10 + _A73 * k30 + _A74 * k40 + _A75 * k50 + _A76 * k60)
        z1 = y1 + h * (_A71 * k11 + _A73 * k31 + _A74 * k41 + _A75 * k51 + _A76 * k61)
        k70, k71 = _rates(z0, z1, sigma, iOm, par, ce0, ce2, co1, co3)
        e0 = h * (_E1 * k10 + _E3 * k30 + _E4 * k40 + _E5 * k50 + _E6 * k60 + _E7 * k70)
        e1 = h * (_E1 * k11 + _E3 * k31 + _E4 * k41 + _E5 * k51 + _E6 * k61 + _E7 * k71)
        scale = atol + rtol * max(abs(z0), abs(z1))
        ratio = max(abs(e0), abs(e1)) / scale
        finite = math.isfinite(ratio)
        if finite and ratio <= 1.0:
            y0, y1, t, k10, k11 = z0, z1, t + h, k70, k71
            accepted = True
        else:
            accepted = False
        fac = 0.9 * max(ratio, 1e-10) ** -0.2 if finite else 0.2
        h = h * min(max(fac, 0.2), 5.0)
        if accepted:
            if math.hypot(y0, y1) >= a_lim:
                return True
            rate = max(abs(k10), abs(k11))
            if rate < settled_rate or t >= t_end:
                return False
            if rate < 1e-3 and step % 2 == 0 and _captured(y0, y1, sigma, a_lim, par, ce0, ce2, co1, co3, iters,
                                                                   first_step):
                return False
        if h < 1e-9:
            return False
    return False


@njit(cache=True)
def _start(Om: float, a_lim: float, par: Array, ce0: Array, ce2: Array, co1: Array, co3: Array) -> tuple[float, float]:
    """The small-amplitude steady state at Ω: the linear state (engine._linear_state), polished by Newton."""
    c1, c4, c7, E, beta, xi = par[_P_C1], par[_P_C4], par[_P_C7], par[_P_E], par[_P_BETA], par[_P_XI]
    F1 = 4.0 * beta * E * (c4 + c1 * par[_P_B0] + c7)
    k = 2.0 * E * (c1 * par[_P_B1] + 2.0 * c7) * (1.0 + 0.5 * beta**2)
    Z = F1 / complex(1.0 - k - Om**2, xi * Om)
    A, th = abs(Z), math.atan2(Z.imag, Z.real)
    A, th, _, _ = _steady_state_at(min(A, 0.5 * a_lim), th, Om**2 - 1.0, 30, np.inf, par, ce0, ce2, co1, co3)
    return A, th


@njit(cache=True)
def classify_points(cfg: Array, par: Array, ce0: Array, ce2: Array, co1: Array, co3: Array, a_lim: Array, lo: float,
                    hi: float, topo: NDArray[np.int64], up: Array, down: Array, max_A: Array,
                    n_folds: NDArray[np.int64], pulled_up: NDArray[np.bool_], pulled_down: NDArray[np.bool_]) -> None:
    """Topology (0–3 for A–D), up and down fold Ω, largest A, folds of the curve from Ω_lo and the two
    sweeps' pull-in of every point (rows of `par`, `ce*`, `co*`), written into the output arrays."""
    s_lo, s_hi = lo**2 - 1.0, hi**2 - 1.0
    max_folds, offset = int(cfg[_MAX_FOLDS]), cfg[_OFFSET]
    left = np.empty((max_folds, 3))
    right = np.empty((max_folds, 3))
    for i in range(par.shape[0]):
        P, e0, e2, o1, o3, lim = par[i], ce0[i], ce2[i], co1[i], co3[i], a_lim[i]
        A0, t0 = _start(lo, lim, P, e0, e2, o1, o3)
        end, nf, mA = _walk(A0, t0, True, s_lo - 1e-12, s_hi, lim, P, e0, e2, o1, o3, left, cfg)
        n_folds[i] = nf
        fu = np.full(3, np.nan)
        fd = np.full(3, np.nan)
        if end == OMEGA_MAX:
            if nf > 0:
                code = 1
                k_hi, k_lo = -1, -1
                for k in range(min(nf, max_folds)):
                    w = left[k, 2]
                    if math.isnan(w):
                        continue
                    if k_hi < 0 or w > left[k_hi, 2]:
                        k_hi = k
                    if k_lo < 0 or w < left[k_lo, 2]:
                        k_lo = k
                if k_hi >= 0:
                    fu[:] = left[k_hi]
                    fd[:] = left[k_lo]
            else:
                code = 0
        else:
            A1, t1 = _start(hi, lim, P, e0, e2, o1, o3)
            _, _, mB = _walk(A1, t1, False, s_lo, s_hi + 1e-12, lim, P, e0, e2, o1, o3, right, cfg)
            fu[:] = left[0]
            fd[:] = right[0]
            code = 2 if (math.isfinite(fu[2]) and math.isfinite(fd[2]) and fd[2] < fu[2]) else 3
            mA = max(mA, mB)
        topo[i] = code
        max_A[i] = mA
        up[i], down[i] = fu[2], fd[2]
        pu = code != 0
        pd = code != 0
        if code != 0 and math.isfinite(fu[2]):
            Om_j = fu[2] * (1.0 + offset)
            pu = _jump_pulls_in(fu[0], fu[1], Om_j**2 - 1.0, lim, P, e0, e2, o1, o3, cfg)
        if code != 0 and math.isfinite(fd[2]):
            Om_j = fd[2] * (1.0 - offset)
            pd = _jump_pulls_in(fd[0], fd[1], Om_j**2 - 1.0, lim, P, e0, e2, o1, o3, cfg)
        pulled_up[i], pulled_down[i] = pu, pd


@njit(cache=True)
def _sense_gradient(X: float, c1: float, c5: float, c6: float, c7: float, E: float, gamma: float) -> float:
    """dV_C/dX = X + γX³ − F_EY(X), exact comb force at the DC bias (engine._gradient)."""
    fp = (1.0 + 1.0 / (c5 + c6 * X)) / ((c5 + c6 * X) + math.log(c5 + c6 * X))
    fm = (1.0 + 1.0 / (c5 - c6 * X)) / ((c5 - c6 * X) + math.log(c5 - c6 * X))
    u, v = 1.0 / (1.0 - X), 1.0 / (1.0 + X)
    return X + gamma * X**3 - ((c1 * E) * (fp - fm) + (c7 * E) * (u * u - v * v))


@njit(cache=True)
def pull_in_amplitudes(c1: Array, c5: Array, c6: Array, c7: Array, E: Array, gamma: Array, grid: Array,
                       out: Array) -> None:
    """X_p of every point into `out` (engine.pull_in_amplitudes without the X = 0 stability test, which the
    caller applies): the first grid point where dV_C/dX ≤ 0, then bisection of the grid interval before
    it (NaN where the first grid point already has dV_C/dX ≤ 0 or none has)."""
    for i in range(c1.shape[0]):
        k = -1
        for j in range(grid.shape[0]):
            if not _sense_gradient(grid[j], c1[i], c5[i], c6[i], c7[i], E[i], gamma[i]) > 0:
                k = j
                break
        if k <= 0:
            out[i] = np.nan
            continue
        lo, hi = grid[k - 1], grid[k]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if mid == lo or mid == hi:
                break
            if _sense_gradient(mid, c1[i], c5[i], c6[i], c7[i], E[i], gamma[i]) > 0:
                lo = mid
            else:
                hi = mid
        out[i] = 0.5 * (lo + hi)


@njit(cache=True)
def _f(u: float) -> float:
    """f of the normalised overlap u (dynamics.core.electrostatics.f_of_overlap)."""
    return (1.0 + 1.0 / u) / (u + math.log(u))


@njit(cache=True)
def peak_drive_rises(c1: Array, c4: Array, c5: Array, c6: Array, c7: Array, E: Array, beta: Array, gamma: Array,
                     probe: Array, out: NDArray[np.bool_]) -> None:
    """Whether X + γX³ − F_EX(X, cos Ωτ = 1) (exact comb force at the peak of the AC drive) is > 0 at some
    of the amplitudes `probe`, per point into `out` (the first test of engine.validity's well check)."""
    for i in range(c1.shape[0]):
        wp, wm = (1.0 + beta[i]) ** 2, (1.0 - beta[i]) ** 2
        out[i] = False
        for X in probe:
            F = (c1[i] * E[i] * (_f(c5[i] + c6[i] * X) * wp - _f(c5[i] - c6[i] * X) * wm)
                 + c7[i] * E[i] * (wp / (1.0 - X) ** 2 - wm / (1.0 + X) ** 2) + 4.0 * c4[i] * E[i] * beta[i])
            if X + gamma[i] * X**3 - F > 0:
                out[i] = True
                break
