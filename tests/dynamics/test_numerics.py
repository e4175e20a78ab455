"""The shared numerical building blocks: damped Newton, threshold bisection, crossings of sampled curves."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics.numerics import bisect, crossings, damped_newton

pytestmark = pytest.mark.unit   # pure functions: the `pytest -m unit` tier


def _squares(targets):
    """Rows z = (x, a): solve x² = a for the free column x (a held fixed)."""
    def fun(z, rows):
        assert np.array_equal(z[:, 1], targets[rows])          # fixed column and row indices passed through
        return (z[:, :1] ** 2 - z[:, 1:]), (2 * z[:, :1])[:, :, None]
    return fun


def test_damped_newton_converges_per_row_and_abandons_bad_rows():
    """√a from x = 1 for a = 4, 9, 2 (quadratic convergence to 1e-14); a row starting at x = 0 has a
    singular Jacobian and is abandoned without stopping the others; a row that must leave the valid
    set (x < 2.5 while √9 = 3) is abandoned there."""
    a = np.array([4.0, 9.0, 2.0, 4.0])
    z0 = np.column_stack([[1.0, 1.0, 1.0, 0.0], a])
    z, ok = damped_newton(_squares(a), z0, free=slice(0, 1), max_step=0.5, tol=1e-14, max_iter=60)
    assert ok.tolist() == [True, True, True, False]
    np.testing.assert_allclose(z[:3, 0], np.sqrt(a[:3]), rtol=1e-15)
    assert np.all(z[:, 1] == a)
    z, ok = damped_newton(_squares(a), z0, free=slice(0, 1), max_step=0.5, tol=1e-14, max_iter=60,
                          valid=lambda zz: zz[:, 0] < 2.5)
    assert ok.tolist() == [True, False, True, False]


def test_damped_newton_step_cap():
    """With max_step 0.5 the first step from x = 1 towards √9 (full step 4) is 0.5 long."""
    a = np.array([9.0])
    z, ok = damped_newton(_squares(a), np.array([[1.0, 9.0]]), free=slice(0, 1), max_step=0.5, tol=1e-14,
                          max_iter=1)
    assert not ok[0] and z[0, 0] == pytest.approx(1.5, abs=1e-15)


def test_bisect_brackets_the_threshold_to_the_tolerance():
    calls = []
    lo, hi = bisect(lambda v: calls.append(v) or v < np.pi, 0.0, 10.0, 1e-6)
    assert lo < np.pi <= hi and hi - lo <= 1e-6 and len(calls) == int(np.ceil(np.log2(10.0 / 1e-6)))


def test_crossings_interpolate_every_bracketing_segment():
    x = np.array([0.0, 2.0, 2.0, 1.0, 3.0])
    out = crossings(x, 1.5)
    assert [i for i, _ in out] == [0, 2, 3]
    for i, w in out:
        assert x[i] + w * (x[i + 1] - x[i]) == pytest.approx(1.5, abs=1e-15)
    # a level met exactly at a sample counts for both segments touching it; the flat segment is skipped
    assert crossings(x, 2.0) == [(0, 1.0), (2, 0.0), (3, 0.5)]
