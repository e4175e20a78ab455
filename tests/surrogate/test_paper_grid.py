"""The FEM paper-grid campaign against the published polynomial.

Fits the committed campaign ``data/campaigns/paper-results`` (θ = −2…2° step 0.08°, T = 240…360 K step
10 K) in the paper's form and compares with ``zhang2022`` over the whole grid. Tolerances: K within 3 %
and Γ within 5 %, the project's acceptance bounds for the FE reproduction (goals 1 % and 2 % are reported,
not asserted). The FEM is calibrated only in its two support springs at θ = 0, 300 K
(docs/theory/flexure.rst); nothing here is tuned to the published numbers (the gauge c0 is a choice of units for
the two factors and leaves every prediction unchanged).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import surrogate
from surrogate.campaign import read_campaign
from surrogate.compare import coefficient_rows, compare_surrogates
from surrogate.fit import fit_campaign
from surrogate.forms import evaluate_model

REPO = Path(__file__).resolve().parents[2]
CAMPAIGN = REPO / "data" / "campaigns" / "paper-results"


def test_the_committed_paper_grid_campaign_is_present():
    """The campaign is committed data: missing files are a defect and fail here (never a skip)."""
    missing = [name for name in ("manifest.json", "stiffness.csv", "forces.csv") if not (CAMPAIGN / name).is_file()]
    assert not missing, (f"{CAMPAIGN} lacks {missing}: the committed paper-grid campaign is incomplete; restore it "
                         "with `git checkout -- data/campaigns/paper-results`.")


class _InMemory(surrogate.StiffnessSurrogate):
    def __init__(self, result):
        self.ref, self.domain, self.provenance = "fresh-fit@0", {k: tuple(v) for k, v in result.domain.items()}, {}
        self._model = result.model
        self.document = {"model": result.model}

    def _evaluate(self, theta_deg, temperature_K):
        return evaluate_model(self._model, theta_deg, temperature_K)


@pytest.fixture(scope="module")
def paper_fit():
    campaign = read_campaign(CAMPAIGN)
    return campaign, fit_campaign(campaign, "paper")


def test_campaign_covers_the_paper_grid(paper_fit):
    campaign, result = paper_fit
    theta, temp = np.unique(campaign.stiffness["theta_deg"]), np.unique(campaign.stiffness["temperature_K"])
    np.testing.assert_allclose(theta, np.linspace(-2, 2, 51), atol=1e-9)
    np.testing.assert_allclose(temp, np.arange(240.0, 361.0, 10.0), atol=1e-9)
    assert campaign.stiffness["theta_deg"].size == 51 * 13


def test_paper_form_fit_matches_zhang2022_over_the_whole_grid(paper_fit):
    _, result = paper_fit
    fitted, published = _InMemory(result), surrogate.load("zhang2022")
    comparison = compare_surrogates(fitted, published)
    print(f"\nFEM paper-form fit vs zhang2022 over {comparison.n_points} points: K max rel err "
          f"{comparison.K_max_rel_err:.3%} at {comparison.K_max_rel_err_at}, Γ max rel err "
          f"{comparison.Gamma_max_rel_err:.3%} at {comparison.Gamma_max_rel_err_at}")
    for row in coefficient_rows(fitted, published):
        print(f"{row['output']:<15}{row['coefficient']:<8}{row['surrogate']:>16.8g}{row['against']:>16.8g}"
              f"{row['rel_diff']:>+10.2%}")
    assert comparison.K_max_rel_err < 0.03
    assert comparison.Gamma_max_rel_err < 0.05
    # The form itself fits the FEM points (its residual is far below the tolerances above).
    assert result.metrics["K_N_per_m"]["train"]["max_rel_err"] < 0.01
    assert result.metrics["Gamma_N_per_m3"]["train"]["max_rel_err"] < 0.01


def test_committed_fem_paper_v0001_is_this_campaigns_fit(paper_fit):
    campaign, result = paper_fit
    stored = surrogate.load("fem-paper@1")  # shipped with the package
    recorded = stored.provenance["campaign"]["results_sha256"]
    assert recorded["stiffness.csv"] == campaign.file_sha256["stiffness.csv"]
    theta, temp = np.meshgrid(np.linspace(-2, 2, 51), np.arange(240.0, 361.0, 10.0), indexing="ij")
    fresh = evaluate_model(result.model, theta, temp)
    values = stored.evaluate(theta, temp)
    # Same data, same deterministic fit (possibly another numpy/scipy build): equal to 1e-9 relative.
    np.testing.assert_allclose(values.K_N_per_m, fresh[0], rtol=1e-9)
    np.testing.assert_allclose(values.Gamma_N_per_m3, fresh[1], rtol=1e-9)
