"""Regions A–D of the V_D–V_A plane (paper Sec. 4.1, Figs. 12 and 14) from the drive frequency response.

The drive slow flow does not depend on the sense, so the regions are a property of the drive
response curve A1(Ω) inside the pull-in boundary A1 < X_p (:func:`dynamics.continuation.frequency_response`,
drive only). Continuing from the small-amplitude solution at the low end Ω_lo of a window wide enough
to contain the whole resonance, the classification is topological:

* **A** — the curve reaches the high end Ω_hi without a fold: unique response, no jump.
* **B** — the curve reaches Ω_hi with folds: hysteresis (jump down on the up-sweep, up on the
  down-sweep), no pull-in. The boundary A|B is the hysteresis set H (cusp).
* **C** — the curve from Ω_lo does not reach Ω_hi: the response has pinched into two curves ("two
  curves", Fig. 14c), the left one running back at large amplitude towards the pull-in boundary. The
  left curve's fold (where an up-sweep must leave it) lies at a higher Ω than the right curve's first
  fold (where a down-sweep must leave it), so each jump has a stable state to land on; whether the
  jump transient itself crosses X_p is a question for the sweeps (in the slow flow the up-sweep jump
  from the high fold does pull in). The boundary B|C is the bifurcation set B (the pinch).
* **D** — two curves whose fold ranges do not overlap: at the up-sweep's jump there is no stable state
  on the right curve and vice versa, so both sweeps end in pull-in. The boundary C|D is the
  double-limit set DL (both folds at one Ω).

A curve that reaches the pull-in boundary before any fold counts as no fold for that sweep (D).

Forcing scale (equations.md §(c)7) — decision: **N counts both faces of every finger
(``GyroscopeParameters(force_factor=2)``)**. With the literal N (factor 1) the Fig. 14 points
(10,10), (30,10), (30,30), (40,40) V at θ = 0 classify A, B, B, C and Fig. 11b (20 V, 10 V) shows no
jump; with factor 2 they classify A, B, C, D, Fig. 11b jumps and Fig. 11a (20 V, 5 V, ±2°) is unique,
as the paper states. The figures only bracket the factor — A, B, C, D and the Fig. 11b jump hold for
factors between about 1.7 and 2.9 (the region boundaries depend almost only on N·V_D·V_A) — and 2 is
chosen inside that band because it is the physical count of capacitor gaps of an interdigitated comb
(each moving finger has two sidewalls facing fixed fingers), not by fitting. Still disagreeing: Fig. 11c (10 V, 30 V,
±1°) shows a jump but no pull-in under either factor, and the DL set moves to lower voltages for
θ < 0 (the paper says top right for every θ ≠ 0). This reading is the project-wide
default: :data:`dynamics.model.PAPER_FORCE_FACTOR` (= 2) is the default of
``GyroscopeParameters.force_factor`` and of every ``--force-factor`` CLI option.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dynamics.continuation import ContinuationOptions, FrequencyResponse, frequency_response
from dynamics.errors import ContinuationError, DynamicsError
from dynamics.model import PAPER_FORCE_FACTOR  # re-exported: the one definition lives in dynamics.model

__all__ = ["PAPER_FORCE_FACTOR", "REGION_MEANINGS", "RegionResult", "add_subcommands", "classify_region",
           "region_from_response"]

#: One-line meaning of each region (Fig. 12, claim 13 of equations.md §d).
REGION_MEANINGS = {
    "A": "unique periodic response, no jump",
    "B": "hysteresis: jump down on the up-sweep, up on the down-sweep, no pull-in",
    "C": "two response curves (the main curve has pinched off); their fold ranges overlap",
    "D": "two response curves with disjoint fold ranges: both sweeps end in pull-in",
}

#: Default Ω window: contains the backbone up to the pull-in amplitude for θ ∈ [−2°, 2°].
DEFAULT_WINDOW = (0.85, 1.2)


@dataclass(frozen=True)
class RegionResult:
    """Region of one operating point and the response features that decided it.

    ``up_jump_Omega``: where an up-sweep leaves the curve from Ω_lo (its last fold; None if it
    never folds); ``down_jump_Omega``: where a down-sweep leaves the curve from Ω_hi (first fold).
    ``fold_Omega``: every located drive fold. ``pull_in_amplitude_m`` = X_p·x0.
    """

    region: str
    n_curves: int
    fold_Omega: tuple[float, ...]
    up_jump_Omega: float | None
    down_jump_Omega: float | None
    max_A_d_m: float
    pull_in_amplitude_m: float
    omega_range: tuple[float, float]

    @property
    def meaning(self) -> str:
        return REGION_MEANINGS[self.region]

    def to_dict(self) -> dict[str, Any]:
        return {"schema": "gyrobeam/region", "schema_version": 1, "region": self.region,
                "meaning": self.meaning, "n_curves": self.n_curves, "fold_Omega": list(self.fold_Omega),
                "up_jump_Omega": self.up_jump_Omega, "down_jump_Omega": self.down_jump_Omega,
                "max_A_d_m": self.max_A_d_m, "pull_in_amplitude_m": self.pull_in_amplitude_m,
                "omega_range": list(self.omega_range)}


def region_from_response(resp: FrequencyResponse) -> RegionResult:
    """Classify a drive frequency response (see the module docstring)."""
    lo, hi = resp.omega_range
    start = [k for k, b in enumerate(resp.branches) if b.end_reasons[0] == "omega-min"]
    end = [k for k, b in enumerate(resp.branches) if b.end_reasons[0] == "omega-max"]
    folds = sorted(f.Omega for f in resp.folds if f.kind == "drive")
    max_A = max(float(b.A_d.max()) for b in resp.branches) * resp.x0_m
    a_p = resp.amplitude_limit * resp.x0_m
    left = resp.branches[start[0]]
    left_folds = [f.Omega for f in resp.folds if f.kind == "drive" and f.branch == start[0]]
    if left.end_reasons[1] == "omega-max":
        region = "B" if left_folds else "A"
        # on one S-shaped curve the up-sweep leaves at the high fold, the down-sweep at the low fold
        up = max(left_folds) if left_folds else None
        down = min(left_folds) if left_folds else None
        return RegionResult(region, 1, tuple(folds), up, down, max_A, a_p, (lo, hi))
    # the curve from Ω_lo does not reach Ω_hi: two curves
    up = _first_fold_along(resp, start[0])
    down = _first_fold_along(resp, end[0]) if end else None
    overlap = up is not None and down is not None and down < up
    return RegionResult("C" if overlap else "D", 1 + len(end), tuple(folds), up, down, max_A, a_p, (lo, hi))


def _first_fold_along(resp: FrequencyResponse, k: int) -> float | None:
    """Ω of the first drive fold met when walking branch k from its start (None if none)."""
    b = resp.branches[k]
    best = None
    for f in resp.folds:
        if f.branch != k or f.kind != "drive":
            continue
        zf = np.append(f.z[:2], f.sigma)
        d = np.max(np.abs(np.column_stack([b.z[:, :2], b.sigma]) - zf), axis=1)
        idx = int(np.argmin(d))
        if best is None or idx < best[0]:
            best = (idx, f.Omega)
    return None if best is None else best[1]


def classify_region(params: Any, *, omega_range: tuple[float, float] = DEFAULT_WINDOW,
                    force_model: str = "taylor", options: ContinuationOptions | None = None) -> RegionResult:
    """Region A–D of the operating point whose non-dimensional model is `params`.

    Examples
    --------
    >>> from dynamics import GyroscopeModel
    >>> classify_region(GyroscopeModel(vd_V=10.0, va_V=10.0).nondim).region
    'A'
    """
    resp = frequency_response(params, omega_range=omega_range, force_model=force_model,
                              multistart=False, sense=False, options=options)
    return region_from_response(resp)


# ---------------------------------------------------------------------------------------------------
# Command line: python -m dynamics region
# ---------------------------------------------------------------------------------------------------

def _cmd_region(args: Any) -> int:
    from dynamics._cli import _print, build_model_from_args

    model = build_model_from_args(args)
    try:
        res = classify_region(model.nondim, omega_range=(args.omega_from, args.omega_to),
                              force_model=args.force_law)
    except ContinuationError as err:          # an expected failure for the CLI: one line, exit 1
        raise DynamicsError(str(err)) from err
    data = res.to_dict()
    data.update(vd_V=model.vd_V, va_V=model.va_V, theta_deg=model.theta_deg,
                force_factor=model.params.force_factor)
    if args.json:
        _print(data, True)
    else:
        print(f"region {res.region}: {res.meaning}")
        print(f"drive folds at Omega = {', '.join(f'{w:.5f}' for w in res.fold_Omega) or 'none'}; "
              f"max A_d = {res.max_A_d_m * 1e6:.3f} um; pull-in amplitude {res.pull_in_amplitude_m * 1e6:.3f} um")
    return 0


def add_subcommands(subparsers: Any) -> None:
    """Register ``region`` with the dynamics CLI (called by :mod:`dynamics._cli`)."""
    from dynamics._cli import _add_operating_point

    p = subparsers.add_parser("region", help="classify an operating point into regions A-D (Fig. 12)")
    _add_operating_point(p, va=True)
    p.add_argument("--omega-from", type=float, default=DEFAULT_WINDOW[0],
                   help=f"lowest Ω of the analysed window (default {DEFAULT_WINDOW[0]})")
    p.add_argument("--omega-to", type=float, default=DEFAULT_WINDOW[1],
                   help=f"highest Ω (default {DEFAULT_WINDOW[1]})")
    p.add_argument("--force-law", choices=("taylor", "exact"), default="taylor",
                   help="forces averaged (default taylor, the paper's slow flow)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_region)

