"""The drive response curve of many operating points at once, traced in the (A, θ1) plane.

Eliminating σ with its closed form σ_ss(A, cos θ1) (:mod:`dynamics.batch.coefficients`) leaves one
equation for the steady states,

    G(A, θ) = sin θ · (p0(A) + p1(A) cos θ) + (ξA/2) Ω(A, θ) = 0,    Ω = √(1 + σ_ss(A, cos θ)),

whose zero set is the whole response curve (its crossings of a line A = const are the admissible roots
of the quartic). The curve is smooth in (A, θ) even where it is steep in Ω, so it is followed with
a vectorised predictor–corrector (tangent step plus the curvature of the last two tangents, then
Gauss–Newton back onto G = 0) with per-point step control, every point of a chunk advancing together.
This is the numpy reference of the compiled per-point kernel :mod:`dynamics.batch.kernel`. Along the curve

    dσ/ds = σ_A t_A − sin θ σ_c t_θ ∝ det of the 2×2 steady-state Jacobian,

so its sign changes are the folds (dΩ/ds = 0) and its sign is the stability (stable where σ grows along
t = (G_θ, −G_A)). Each fold is refined by regula falsi on dσ/ds along the bracketing chord, projected
onto the curve (docs/theory/batch.rst).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dynamics.batch.coefficients import drive_coefficients

__all__ = ["CurveWalk", "walk", "steady_state_at", "jump_pulls_in", "JUMP_DECAY_TIMES", "JUMP_SETTLED_RATE", "CAPTURE_ITERATIONS", "CAPTURE_FIRST_STEP", "JUMP_RTOL", "JUMP_ATOL", "MAX_STEPS", "MAX_FOLDS", "FOLD_CHORD_TOL", "WALK_TOL", "FOLD_TOL", "OMEGA_MAX", "OMEGA_MIN", "PULL_IN",
           "UNFINISHED"]

Array = NDArray[np.float64]

#: Most accepted steps of one walk (the curve is about 3–6 long in (A, θ); steps are 1e-5 to 0.04).
MAX_STEPS = 3000
#: Most folds recorded per walk (a response curve of this slow flow has at most a few).
MAX_FOLDS = 6
#: |G| / |p0| at which a point counts as on the curve: for the walk's steps (they only sample the sign of
#: the fold function and the end tests) and for the refined folds (whose Ω is reported).
WALK_TOL, FOLD_TOL = 1e-9, 1e-11
#: A fold is refined until its position along the bracketing chord (a fraction of it) moves less than
#: this: Ω is stationary at a fold, so its error is of the order of this squared (times the chord, ≤ H_MAX).
FOLD_CHORD_TOL = 1e-9
#: Largest and smallest step of a walk (arc length in the (A, θ) plane).
H_MAX, H_MIN = 0.04, 1e-7
#: End reasons of a walk.
OMEGA_MAX, OMEGA_MIN, PULL_IN, UNFINISHED = 1, 2, 3, 4


def _sub(cols: dict[str, Array], idx: NDArray[np.intp]) -> dict[str, Array]:
    return {k: v[idx] for k, v in cols.items()}


def _evaluate(cols: dict[str, Array], A: Array, th: Array, law: str,
              series: Array | None) -> tuple[Array, Array, Array, Array, Array, Array]:
    """G, ∇G = (G_A, G_θ), σ_ss and the fold function D = σ_A G_θ + sin θ σ_c G_A at (A, θ)."""
    co = drive_coefficients(cols, A, force_law=law, derivatives=True, series=series)
    dp0, dp1, ds0, ds1, ds2 = co.derivatives()
    c, s = np.cos(th), np.sin(th)
    xi = cols["xi"]
    w = co.p0 + co.p1 * c
    sig = co.sigma(c)
    Om = np.sqrt(np.maximum(1.0 + sig, 1e-300))
    sig_A = ds0 + c * (ds1 + c * ds2)
    sig_c = co.s1 + 2.0 * co.s2 * c
    G = s * w + 0.5 * xi * A * Om
    G_A = s * (dp0 + dp1 * c) + 0.5 * xi * Om + 0.25 * xi * A * sig_A / Om
    G_t = c * w - s * s * co.p1 - 0.25 * xi * A * s * sig_c / Om
    D = sig_A * G_t + s * sig_c * G_A
    return G, G_A, G_t, sig, D, np.abs(co.p0) + 1e-300


_Eval = tuple[Array, Array, Array, Array, Array]


def _project(cols: dict[str, Array], A: Array, th: Array, law: str, series: Array | None,
             iters: int = 3, tol: float = FOLD_TOL) -> tuple[Array, Array, NDArray[np.bool_], _Eval]:
    """Gauss–Newton onto G = 0 from (A, θ), at most `iters` steps and none once |G| ≤ `tol` times its
    scale |p0|: returns A, θ and whether |G| fell below that
    (a trial point far off the curve may overflow: it is then not converged, and its step is rejected)."""
    with np.errstate(all="ignore"):
        return _project_quiet(cols, A, th, law, series, iters, tol)


def _project_quiet(cols: dict[str, Array], A: Array, th: Array, law: str, series: Array | None,
                   iters: int, tol: float) -> tuple[Array, Array, NDArray[np.bool_], _Eval]:
    G, GA, Gt, sig, D, scale = _evaluate(cols, A, th, law, series)
    for _ in range(iters):
        move = ~(np.abs(G) <= tol * scale)         # a converged point takes no more steps
        if not np.any(move):
            break
        n2 = GA * GA + Gt * Gt
        A = np.where(move, np.clip(A - G * GA / n2, 1e-9, 1.0 - 1e-9), A)
        th = np.where(move, th - G * Gt / n2, th)
        G, GA, Gt, sig, D, scale = _evaluate(cols, A, th, law, series)
    return A, th, np.abs(G) <= tol * scale, (G, GA, Gt, sig, D)


@dataclass
class CurveWalk:
    """One walk per point: how it ended, its folds (Ω, in walking order), the largest A reached."""

    end: NDArray[np.int64]
    n_folds: NDArray[np.int64]
    fold_Omega: Array            # (P, MAX_FOLDS), NaN-padded, in walking order
    fold_A: Array
    fold_theta: Array
    max_A: Array


def steady_state_at(cols: dict[str, Array], A: Array, th: Array, sigma: Array, law: str,
                    series: Array | None, iters: int = 30, first_step: float | None = None
                    ) -> tuple[Array, Array, NDArray[np.bool_], NDArray[np.bool_]]:
    """Newton on (g1, σ_ss − σ) = 0 in (A, θ) at fixed σ from (A, θ); returns A, θ, converged, stable.
    With `first_step`, a point whose first (undamped) Newton step moves A or Aθ by more than that is
    given up at once (not converged, left where it was).

    g1 = sin θ (p0 + p1 cos θ) + ξΩA/2 = −ΩA′; the slow-flow Jacobian has trace −ξΩ and a determinant of
    the sign of −det ∂(g1, σ_ss)/∂(A, θ), so a steady state is stable where that Newton determinant is < 0.
    """
    A, th = A.copy(), th.copy()
    ok = np.zeros(A.shape, dtype=bool)
    det = np.full(A.shape, np.nan)
    far = np.zeros(A.shape, dtype=bool)
    for k in range(iters):
        co = drive_coefficients(cols, A, force_law=law, derivatives=True, series=series)
        dp0, dp1, ds0, ds1, ds2 = co.derivatives()
        c, s = np.cos(th), np.sin(th)
        xi = cols["xi"]
        Om = np.sqrt(1.0 + sigma)
        w = co.p0 + co.p1 * c
        g1 = s * w + 0.5 * xi * Om * A
        g2 = co.sigma(c) - sigma
        a11 = s * (dp0 + dp1 * c) + 0.5 * xi * Om
        a12 = c * w - s * s * co.p1
        a21 = ds0 + c * (ds1 + c * ds2)
        a22 = -s * (co.s1 + 2.0 * co.s2 * c)
        det = a11 * a22 - a12 * a21
        dA = (g1 * a22 - g2 * a12) / det
        dt = (a11 * g2 - a21 * g1) / det
        if k == 0 and first_step is not None:
            far = ~(np.maximum(np.abs(dA), A * np.abs(dt)) <= first_step)
        dA, dt = np.where(far, 0.0, dA), np.where(far, 0.0, dt)
        step = np.maximum(np.abs(dA) / 0.05, np.abs(dt) / 0.3)
        damp = np.where(step > 1.0, 1.0 / np.maximum(step, 1.0), 1.0)
        A = np.clip(A - damp * dA, 1e-12, 1.0 - 1e-12)
        th = th - damp * dt
        ok = (np.abs(dA) < 1e-14 * np.maximum(A, 1e-3)) & (np.abs(dt) < 1e-13) & ~far
        if np.all(ok | far | ~np.isfinite(A)):
            break
    return A, th, ok, det < 0


def walk(cols: dict[str, Array], A0: Array, th0: Array, increasing: bool, sigma_lo: Array, sigma_hi: Array,
         a_lim: Array, law: str, series: Array | None) -> CurveWalk:
    """Follow the curve from steady states (A0, θ0) in the direction where σ increases (`increasing`) or
    decreases, until it leaves [σ_lo, σ_hi] or reaches A = a_lim (pull-in)."""
    P = A0.shape[0]
    end = np.zeros(P, dtype=np.int64)
    nf = np.zeros(P, dtype=np.int64)
    fold_O = np.full((P, MAX_FOLDS), np.nan)
    fold_A = np.full((P, MAX_FOLDS), np.nan)
    fold_T = np.full((P, MAX_FOLDS), np.nan)
    max_A = A0.copy()
    brackets = np.full((P, MAX_FOLDS, 4), np.nan)
    A, th = A0.copy(), th0.copy()
    _, GA, Gt, sig, D = _project(cols, A, th, law, series, iters=0, tol=WALK_TOL)[3]
    tA, tt = Gt.copy(), -GA.copy()
    flip = (D > 0) != increasing            # D > 0: σ grows along (G_θ, −G_A)
    tA[flip], tt[flip] = -tA[flip], -tt[flip]
    nrm = np.hypot(tA, tt)
    tA, tt = tA / nrm, tt / nrm
    Dprev = np.where(flip, -D, D)          # dσ/ds along the walking direction (sign)
    kA, kt = np.zeros(P), np.zeros(P)      # curvature of the curve, from the last two tangents
    h = np.full(P, 0.01)
    live = np.arange(P)
    for _ in range(MAX_STEPS):
        if live.size == 0:
            break
        c = _sub(cols, live)
        ser = None if series is None else series[live]
        hl = h[live]
        Ap = np.clip(A[live] + hl * tA[live] + 0.5 * hl * hl * kA[live], 1e-9, 1.0 - 1e-9)
        tp = th[live] + hl * tt[live] + 0.5 * hl * hl * kt[live]
        An, thn, conv, (G, GA, Gt, sg, Dn) = _project(c, Ap, tp, law, ser, tol=WALK_TOL)
        nA, nt = Gt, -GA
        nrm = np.hypot(nA, nt)
        nA, nt = nA / nrm, nt / nrm
        dot = nA * tA[live] + nt * tt[live]
        sgn = np.where(dot < 0, -1.0, 1.0)
        nA, nt = sgn * nA, sgn * nt
        moved = np.hypot(An - A[live], thn - th[live])
        ok = conv & (np.abs(dot) > 0.995) & (moved < 1.5 * h[live]) & np.isfinite(An)
        # rejected: halve the step (give up below the smallest step)
        rej = live[~ok]
        h[rej] *= 0.5
        tiny = rej[h[rej] < H_MIN]
        end[tiny] = UNFINISHED
        acc = live[ok]
        Dw = (sgn * Dn)[ok]                 # dσ/ds along the walking direction
        folded = np.sign(Dw) != np.sign(Dprev[acc])
        fp = acc[folded]
        room = fp[nf[fp] < MAX_FOLDS]
        brackets[room, nf[room]] = np.stack([A[room], th[room], An[ok][folded][nf[fp] < MAX_FOLDS],
                                             thn[ok][folded][nf[fp] < MAX_FOLDS]], axis=-1)
        nf[fp] += 1
        A[acc], th[acc] = An[ok], thn[ok]
        kA[acc], kt[acc] = (nA[ok] - tA[acc]) / moved[ok], (nt[ok] - tt[acc]) / moved[ok]
        tA[acc], tt[acc] = nA[ok], nt[ok]
        Dprev[acc] = Dw
        max_A[acc] = np.maximum(max_A[acc], An[ok])
        h[acc] = np.minimum(1.5 * h[acc], H_MAX)
        sg_ok = sg[ok]
        e = np.where(An[ok] >= a_lim[acc], PULL_IN,
                     np.where(sg_ok >= sigma_hi[acc], OMEGA_MAX, np.where(sg_ok <= sigma_lo[acc], OMEGA_MIN, 0)))
        end[acc] = e
        max_A[acc[e == PULL_IN]] = a_lim[acc[e == PULL_IN]]
        live = live[end[live] == 0]
    end[end == 0] = UNFINISHED
    pts, slot = np.nonzero(np.isfinite(brackets[..., 0]))
    if pts.size:
        fold_A[pts, slot], fold_T[pts, slot], fold_O[pts, slot] = _refine_folds(_sub(cols, pts), brackets[pts, slot], law,
                                                             None if series is None else series[pts])
    return CurveWalk(end, nf, fold_O, fold_A, fold_T, max_A)


def _refine_folds(cols: dict[str, Array], br: Array, law: str, series: Array | None,
                  iters: int = 40) -> tuple[Array, Array, Array]:
    """Folds inside brackets (A0, θ0, A1, θ1) between two curve points: regula falsi (Illinois) on the fold
    function D along the chord, each trial point projected onto G = 0. Returns the fold A, θ and Ω."""
    def at(lam: Array) -> tuple[Array, Array, Array, Array]:
        Ay, ty, _, (_, _, _, sg, D) = _project(cols, br[:, 0] + lam * (br[:, 2] - br[:, 0]),
                                               br[:, 1] + lam * (br[:, 3] - br[:, 1]), law, series, iters=4)
        return D, Ay, ty, sg
    n = br.shape[0]
    a, b = np.zeros(n), np.ones(n)
    fa, Am, Tm, sm = at(a)
    fb = at(b)[0]
    side = np.zeros(n)
    m_prev = np.full(n, -1.0)
    for _ in range(iters):
        with np.errstate(divide="ignore", invalid="ignore"):
            m = np.where(fb != fa, (a * fb - b * fa) / (fb - fa), 0.5 * (a + b))
        m = np.where((m > a) & (m < b), m, 0.5 * (a + b))
        fm, Am, Tm, sm = at(m)
        right = np.sign(fm) == np.sign(fb)
        fa = np.where(right & (side == -1), 0.5 * fa, fa)
        fb = np.where(~right & (side == 1), 0.5 * fb, fb)
        b, fb = np.where(right, m, b), np.where(right, fm, fb)
        a, fa = np.where(right, a, m), np.where(right, fa, fm)
        side = np.where(right, -1.0, 1.0)
        if np.all((b - a < FOLD_CHORD_TOL) | (fm == 0) | (np.abs(m - m_prev) < FOLD_CHORD_TOL)):
            break
        m_prev = m
    return Am, Tm, np.sqrt(1.0 + sm)


# Dormand–Prince 5(4) tableau
_DP_C = (0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0)
_DP_A = ((), (0.2,), (3 / 40, 9 / 40), (44 / 45, -56 / 15, 32 / 9),
         (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
         (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
         (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84))
_DP_E = (35 / 384 - 5179 / 57600, 0.0, 500 / 1113 - 7571 / 16695, 125 / 192 - 393 / 640,
         -2187 / 6784 + 92097 / 339200, 11 / 84 - 187 / 2100, -1 / 40)
#: Slow time [1/τ] a jump is followed at most, in units of the amplitude decay time 2/ξ.
JUMP_DECAY_TIMES = 12.0
#: A jump has settled when every physical slow-flow rate is below this (units of x0 per τ).
JUMP_SETTLED_RATE = 1e-7
#: Newton iterations of one capture test: from within the capture radius 0.05 Newton converges in
#: 4–5; a test that fails only postpones the decision to a later step (it cannot change it).
CAPTURE_ITERATIONS = 6
#: A capture test stops after its first Newton step when that moves A or Aθ by more than this: inside
#: the capture radius 0.05 the first step is about the distance to the state, so twice the radius.
CAPTURE_FIRST_STEP = 0.1
#: Relative and absolute error per step of the jump integration (units of x0).
JUMP_RTOL, JUMP_ATOL = 1e-5, 1e-9


def _cartesian_rates(cols: dict[str, Array], p: Array, q: Array, sigma: Array, law: str,
                     series: Array | None) -> Array:
    """(p', q') of the drive slow flow at fixed σ (physical rates, 1/τ), from the coefficient functions."""
    A = np.hypot(p, q)
    c, s = p / A, -q / A
    co = drive_coefficients(cols, A, force_law=law, series=series)
    Om = np.sqrt(1.0 + sigma)
    dA = (-s * (co.p0 + co.p1 * c) - 0.5 * cols["xi"] * Om * A) / Om
    AdT = 0.5 * A * (co.sigma(c) - sigma) / Om
    return np.stack([dA * c - AdT * s, -dA * s - AdT * c])


def jump_pulls_in(cols: dict[str, Array], A_f: Array, th_f: Array, sigma: Array, a_lim: Array, law: str,
                  series: Array | None, rtol: float = JUMP_RTOL, atol: float = JUMP_ATOL) -> NDArray[np.bool_]:
    """Whether the jump from (A_f, θ_f) at σ pulls in (see :func:`jump_end`)."""
    return jump_end(cols, A_f, th_f, sigma, a_lim, law, series, rtol, atol)[0]


def jump_end(cols: dict[str, Array], A_f: Array, th_f: Array, sigma: Array, a_lim: Array, law: str,
             series: Array | None, rtol: float = JUMP_RTOL, atol: float = JUMP_ATOL) -> tuple[NDArray[np.bool_], Array]:
    """Whether the slow flow at σ, started at the fold state (A_f, θ_f), reaches A = a_lim (pull-in)
    before it settles (all rates below :data:`JUMP_SETTLED_RATE`) or :data:`JUMP_DECAY_TIMES` decay times
    pass: the jump of a sweep a step past the fold (adaptive Dormand–Prince, per point). Returns the
    pull-in flags and the last states (p, q), shape (2, n)."""
    n = A_f.shape[0]
    y = np.stack([A_f * np.cos(th_f), -A_f * np.sin(th_f)])
    t = np.zeros(n)
    h = np.full(n, 0.5)
    t_end = JUMP_DECAY_TIMES * 2.0 / cols["xi"]
    pulled = np.zeros(n, dtype=bool)
    live = np.arange(n)
    with np.errstate(all="ignore"):
        k1 = _cartesian_rates(cols, y[0], y[1], sigma, law, series)
        for step in range(200_000):
            if live.size == 0:
                break
            c = _sub(cols, live)
            ser = None if series is None else series[live]
            sg, hh, yy = sigma[live], h[live], y[:, live]
            ks = [k1[:, live]]
            for i in range(1, 7):
                yi = yy + hh * sum(a * k for a, k in zip(_DP_A[i], ks))
                ks.append(_cartesian_rates(c, yi[0], yi[1], sg, law, ser))
            y5 = yy + hh * sum(a * k for a, k in zip(_DP_A[6], ks))
            err = hh * sum(e * k for e, k in zip(_DP_E, ks))
            scale = atol + rtol * np.max(np.abs(y5), axis=0)
            ratio = np.max(np.abs(err), axis=0) / scale
            ok = np.isfinite(ratio) & (ratio <= 1.0)
            acc = live[ok]
            y[:, acc] = y5[:, ok]
            t[acc] += hh[ok]
            k1[:, acc] = ks[6][:, ok]
            fac = np.where(np.isfinite(ratio), 0.9 * np.maximum(ratio, 1e-10) ** -0.2, 0.2)
            h[live] = hh * np.clip(fac, 0.2, 5.0)
            A = np.hypot(y[0, acc], y[1, acc])
            hit = A >= a_lim[acc]
            pulled[acc[hit]] = True
            rate = np.max(np.abs(k1[:, acc]), axis=0)
            settled = rate < JUMP_SETTLED_RATE
            near = np.flatnonzero(~hit & ~settled & (rate < 1e-3))
            if near.size and step % 2 == 0:
                settled[near] = _captured(_sub(cols, acc[near]), y[:, acc[near]], sigma[acc[near]], a_lim[acc[near]],
                                          law, None if series is None else series[acc[near]])
            done = hit | settled | (t[acc] >= t_end[acc])
            finished = np.zeros(n, dtype=bool)
            finished[acc[done]] = True
            finished[live[h[live] < 1e-9]] = True             # a step collapse: stop, no pull-in found
            live = live[~finished[live]]
    return pulled, y


def _captured(cols: dict[str, Array], y: Array, sigma: Array, a_lim: Array, law: str,
              series: Array | None) -> NDArray[np.bool_]:
    """Whether slow-flow states y = (p, q) have been captured by a stable steady state: Newton from y
    converges to a stable state z* with |y − z*| = r ≤ 0.05 and A* + 2r < a_lim (a spiral that close to a
    stable focus only shrinks, so the jump cannot reach X_p any more). Newton is not tried past a first
    step longer than :data:`CAPTURE_FIRST_STEP` (near the ghost of the fold, where no state is close)."""
    A, th = np.hypot(y[0], y[1]), np.arctan2(-y[1], y[0])
    As, ts, ok, stable = steady_state_at(cols, A, th, sigma, law, series, iters=CAPTURE_ITERATIONS,
                                         first_step=CAPTURE_FIRST_STEP)
    r = np.hypot(As * np.cos(ts) - y[0], -As * np.sin(ts) - y[1])
    return ok & stable & (r <= 0.05) & (As + 2.0 * r < a_lim)
