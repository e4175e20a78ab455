#!/usr/bin/env bash
# The main job on a fresh machine: set up, run a small FEM campaign, fit the stiffness surrogate, compare it
# with the published polynomial (Zhang et al. 2022, eq. 16), draw a drive/sense frequency response and
# write a fast subset of the paper report.  Usage: bash scripts/demo.sh [OUT_DIR]   (default: demo-out)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-demo-out}
export MPLBACKEND=Agg
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e .
py=.venv/bin/python
mkdir -p "$out/figures"

echo "== 1/5 FEM campaign (quick grid: 5 angles x 3 temperatures; resumes if interrupted)" >&2
$py -m fem campaign run data/campaigns/quick.toml --out "$out/campaign-quick"

echo "== 2/5 fit K(theta, T), Gamma(theta, T) in the paper's form and store a new surrogate version" >&2
$py -m surrogate fit "$out/campaign-quick" --name quick --store "$out/surrogates"

echo "== 3/5 compare with the published polynomial zhang2022 over the paper's theta, T grid" >&2
$py -m surrogate compare quick@latest --against zhang2022 --store "$out/surrogates" --plot "$out/figures" --json \
    | tee "$out/compare.json"

echo "== 4/5 drive and sense frequency response at V_D = 30 V, V_A = 10 V, theta = 0 on the FEM surrogate" >&2
$py -m dynamics response --vd 30 --va 10 --theta 0 --surrogate quick@latest --store "$out/surrogates" \
    --plot "$out/figures/response_30V_10V_theta0.png" --json > "$out/response.json"

echo "== 5/5 fast report: a subset of the paper's figures, the claims table, published vs FEM surrogate" >&2
$py -m dynamics report --fast --out "$out/report" --compare fem-paper@1

echo "done: figures in $out/figures, report in $out/report" >&2
