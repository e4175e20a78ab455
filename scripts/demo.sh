#!/usr/bin/env bash
# The main job on a fresh machine: set up, run a small FEM campaign of the paper's device, fit the stiffness
# surrogate, compare it with the published polynomial (Zhang et al. 2022, eq. 16), draw a drive/sense frequency
# response and write a fast subset of the paper report that compares the new surrogate; then print a headline.
# Usage: bash scripts/demo.sh [OUT_DIR]   (default: demo-out; about 3 min on 2 cores from a fresh clone, 2 once installed)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-demo-out}
export MPLBACKEND=Agg
start=$(date +%s)
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[test]"   # with the test tools, so README's next steps work in this venv
py=.venv/bin/python
rm -rf "$out/campaign-quick" "$out/surrogates" "$out/report"   # a rerun starts the demo afresh
mkdir -p "$out/figures"

echo "== 1/5 FEM campaign: quick grid of the zhang2022 device, 5 angles x 3 temperatures, coarse mesh (~5 s)" >&2
$py -m fem campaign run data/campaigns/quick.toml --out "$out/campaign-quick" --quiet > "$out/campaign.json"

echo "== 2/5 fit K(theta, T), Gamma(theta, T) in the paper's form, store it as quick@1" >&2
$py -m surrogate fit "$out/campaign-quick" --name quick --store "$out/surrogates" --json > "$out/fit.json"

echo "== 3/5 compare quick@1 with the published polynomial zhang2022 over the paper's theta, T grid" >&2
$py -m surrogate compare quick@1 --against zhang2022 --store "$out/surrogates" --plot "$out/figures" --json \
    > "$out/compare.json"

echo "== 4/5 drive and sense frequency response at V_D = 30 V, V_A = 10 V, theta = 0 on quick@1 (~10 s)" >&2
$py -m dynamics response --vd 30 --va 10 --theta 0 --surrogate quick@1 --store "$out/surrogates" \
    --plot "$out/figures/response_30V_10V_theta0.png" --json > "$out/response.json"

echo "== 5/5 fast report: a subset of the paper's figures, the 27 claims, quick@1 vs the published fit (under a minute)" >&2
$py -m dynamics report --fast --out "$out/report" --compare quick@1 --store "$out/surrogates" --json \
    > "$out/report.json"

echo >&2
$py scripts/demo_summary.py "$out" "$(( $(date +%s) - start ))"
