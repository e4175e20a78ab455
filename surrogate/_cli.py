"""Command line: ``python -m surrogate fit|list|show|eval|compare|serve``.

stdout carries only results (``--json`` documents, written paths, tables); logs go to stderr.
Exit codes: 0 ok, 1 expected failure (one line on stderr), 2 usage error.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import signal
import sys
from pathlib import Path
from typing import Any, Sequence

from surrogate import BUILTIN, load
from surrogate.errors import SurrogateError
from surrogate.payloads import describe, eval_payload, list_payload
from surrogate.provenance import package_versions
from surrogate.store import DEFAULT_STORE, StoredSurrogate, SurrogateStore

PROG = "python -m surrogate"


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer port, got {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port must be in [0, 65535] (0 picks a free one), got {value}")
    return value


def _print_json(payload: Any) -> None:
    print(json.dumps(payload, indent=2, allow_nan=False))


def _fit(args: argparse.Namespace) -> int:
    from surrogate.campaign import read_campaign
    from surrogate.fit import fit_campaign
    from surrogate.provenance import code_provenance

    campaign = read_campaign(args.campaign, allow_incomplete=args.allow_incomplete)
    result = fit_campaign(campaign, form=args.form)
    provenance = {"campaign": campaign.provenance(), **code_provenance(), "fit": result.fit}
    stored = SurrogateStore(args.store).save(args.name, {"model": result.model, "domain": result.domain,
                                                         "metrics": result.metrics, "provenance": provenance})
    if args.json:
        _print_json({"surrogate": stored.ref, "path": stored.provenance["path"], "metrics": result.metrics})
    else:
        print(stored.provenance["path"])
        for output in ("K_N_per_m", "Gamma_N_per_m3"):
            m = result.metrics[output]
            print(f"{stored.ref} {output}: train max rel err {m['train']['max_rel_err']:.3e}, "
                  f"cross-validated max rel err {m['cv']['max_rel_err']:.3e}", file=sys.stderr)
    return 0


def _list(args: argparse.Namespace) -> int:
    store = SurrogateStore(args.store)
    payload = list_payload(store, BUILTIN)
    if args.json:
        _print_json(payload)
        return 0
    for entry in payload["surrogates"]:
        if entry["builtin"]:
            print(f"{entry['name']}@1\tbuilt-in\tZhang et al. 2022, eq. (16)")
            continue
        for version in entry["versions"]:
            doc = store.load(f"{entry['name']}@{version}").document
            print(f"{entry['name']}@{version}\t{doc['model']['form']}\t{doc['created_utc']}\t"
                  f"campaign {doc['provenance'].get('campaign', {}).get('campaign_id')}")
    return 0


def _show(args: argparse.Namespace) -> int:
    surrogate = load(args.ref, store=args.store)
    payload = describe(surrogate)
    if args.json:
        _print_json(payload)
        return 0
    print(f"surrogate: {surrogate.ref}")
    print("domain: " + ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, (lo, hi) in surrogate.domain.items()))
    if isinstance(surrogate, StoredSurrogate):
        doc = surrogate.document
        print(f"form: {doc['model']['form']}    created: {doc['created_utc']}")
        print(f"campaign: {doc['provenance']['campaign']['campaign_id']}  "
              f"git commit: {doc['provenance'].get('git_commit')}")
        for output in ("K_N_per_m", "Gamma_N_per_m3"):
            m = doc["metrics"][output]
            print(f"{output}: train max rel err {m['train']['max_rel_err']:.3e}, cv max rel err "
                  f"{m['cv']['max_rel_err']:.3e}")
        print(json.dumps(doc["model"], indent=1))
    else:
        print(json.dumps(payload["provenance"], indent=1))
    return 0


def _eval(args: argparse.Namespace) -> int:
    surrogate = load(args.ref, store=args.store)
    payload = eval_payload(surrogate, args.theta, args.temperature, extrapolate=args.extrapolate)
    if args.json:
        _print_json(payload)
    else:
        print(f"{payload['surrogate']}: theta = {args.theta:g} deg, T = {args.temperature:g} K: "
              f"K = {payload['K_N_per_m']:.6g} N/m, Gamma = {payload['Gamma_N_per_m3']:.6g} N/m^3")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from surrogate.compare import coefficient_rows, compare_surrogates, invariant_rows

    surrogate = load(args.ref, store=args.store)
    reference = load(args.against, store=args.store)
    result = compare_surrogates(surrogate, reference, extrapolate=args.extrapolate)
    payload = {**result.to_dict(), "coefficients": coefficient_rows(surrogate, reference),
               "invariants": invariant_rows(surrogate, reference)}
    if args.plot is not None:
        payload["figures"] = [str(p) for p in _plots(args, surrogate, reference)]
    if args.json:
        _print_json(payload)
        return 0
    print(f"{result.surrogate} against {result.against} over {result.n_points} grid points:")
    print(f"  K:     max rel err {result.K_max_rel_err:.4%} at (theta, T) = {result.K_max_rel_err_at}, "
          f"rms {result.K_rms_rel_err:.4%}")
    print(f"  Gamma: max rel err {result.Gamma_max_rel_err:.4%} at (theta, T) = {result.Gamma_max_rel_err_at}, "
          f"rms {result.Gamma_rms_rel_err:.4%}")
    if payload["coefficients"]:
        print(f"  {'output':<15}{'coef':<9}{result.surrogate:>18}{result.against:>18}{'rel diff':>11}")
        for row in payload["coefficients"]:
            print(f"  {row['output']:<15}{row['coefficient']:<9}{row['surrogate']:>18.8g}{row['against']:>18.8g}"
                  f"{row['rel_diff']:>+11.2%}")
        print("  gauge-free invariants:")
        for row in payload["invariants"]:
            print(f"  {row['output']:<15}{row['invariant']:<24}{row['surrogate']:>14.6g}{row['against']:>14.6g}"
                  f"{row['rel_diff']:>+11.2%}")
    for path in payload.get("figures", []):
        print(path)
    return 0


def _plots(args: argparse.Namespace, surrogate: Any, reference: Any) -> list[Path]:
    from surrogate.campaign import read_campaign
    from surrogate.plot import force_displacement_plot, stiffness_plot

    campaign_dir = args.campaign
    if campaign_dir is None and isinstance(surrogate, StoredSurrogate):
        recorded = Path(surrogate.document["provenance"]["campaign"]["path"])
        campaign_dir = recorded if (recorded / "manifest.json").is_file() else None
    campaign = read_campaign(campaign_dir) if campaign_dir is not None else None
    if campaign is None:
        logging.getLogger(__name__).warning("no campaign directory found: figures show no FEM points "
                                            "(pass --campaign DIR)")
    out = Path(args.plot)
    out.mkdir(parents=True, exist_ok=True)
    stem = surrogate.ref.replace("@", "_v")
    return [force_displacement_plot(surrogate, reference, campaign, out / f"fig6_force_displacement_{stem}.png"),
            stiffness_plot(surrogate, reference, campaign, out / f"fig7_stiffness_{stem}.png")]


def _serve(args: argparse.Namespace) -> int:
    from surrogate.service import make_server

    store = SurrogateStore(args.store)
    server = make_server(store, args.host, args.port)
    host, port = server.server_address[:2]
    print(f"serving {store.root} on http://{host}:{port}", flush=True)

    def _stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _stop)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description="Versioned stiffness surrogates K(θ, T), Γ(θ, T).")
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_versions()['gyrobeam']}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, func: Any, help_text: str, ref: bool = False) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        if ref:
            p.add_argument("ref", help="NAME[@VERSION] (VERSION: N, vNNNN or latest), or zhang2022")
        p.add_argument("--store", type=Path, default=DEFAULT_STORE, help="surrogate store (default ./data/surrogates)")
        p.set_defaults(func=func)
        return p

    p = add("fit", _fit, "fit a campaign's stiffness table and store it as the next version of NAME")
    p.add_argument("campaign", type=Path, help="campaign directory (manifest.json, stiffness.csv, forces.csv)")
    p.add_argument("--name", required=True, help="surrogate name (letters, digits, '-', '_')")
    p.add_argument("--form", choices=("paper", "polynomial"), default="paper",
                   help="paper: K=(a+bT)(cubic in θ), Γ=(a+bT)(linear in θ); polynomial: scikit-learn "
                        "polynomial features with cross-validated degree (default: paper)")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="fit a campaign whose manifest says cases are pending or failed")
    p.add_argument("--json", action="store_true", help="print the new reference, path and metrics as JSON")

    p = add("list", _list, "list built-in and stored surrogates")
    p.add_argument("--json", action="store_true")

    p = add("show", _show, "show one surrogate version", ref=True)
    p.add_argument("--json", action="store_true")

    p = add("eval", _eval, "evaluate K [N/m] and Γ [N/m³] at one (θ, T) point", ref=True)
    p.add_argument("--theta", type=_finite_float, required=True, help="inclination θ in degrees")
    p.add_argument("--temperature", type=_finite_float, required=True, help="temperature T in kelvin")
    p.add_argument("--extrapolate", action="store_true", help="allow a point outside the validity domain")
    p.add_argument("--json", action="store_true")

    p = add("compare", _compare, "compare with another surrogate over the paper's θ, T grid", ref=True)
    p.add_argument("--against", default="zhang2022", help="reference surrogate (default zhang2022)")
    p.add_argument("--plot", type=Path, metavar="DIR", help="write figures like the paper's Figs. 6 and 7 to DIR")
    p.add_argument("--campaign", type=Path, metavar="DIR",
                   help="campaign for the figures' FEM points (default: the one recorded in the surrogate)")
    p.add_argument("--extrapolate", action="store_true", help="allow grid points outside a domain")
    p.add_argument("--json", action="store_true")

    p = add("serve", _serve, "serve the store as a read-only JSON HTTP API (see /openapi.json)")
    p.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1)")
    p.add_argument("--port", type=_port, default=8000, help="port (default 8000; 0 picks a free port)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, stream=sys.stderr,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except (SurrogateError, OSError) as err:
        print(f"{parser.prog}: error: {err}", file=sys.stderr)
        return 1
