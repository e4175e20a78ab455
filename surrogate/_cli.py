"""Command line: ``python -m surrogate fit|list|show|eval|compare|serve|keygen|sign|verify``.

stdout carries only results (``--json`` documents, written paths, tables); logs go to stderr. `main`
returns the exit status of the shared skeleton (:mod:`gyrobase.cli`): 0 ok (also when stdout is a pipe
closed early, e.g. ``| head``), 1 expected failure (one line on stderr), 2 usage error, 130 interrupted.
Numbers are plain ASCII decimals (:mod:`gyrobase.numbers`).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any, Sequence

from gyrobase.cli import ArgumentParser, output_dir, output_file, run
from gyrobase.errors import GyrobaseError
from gyrobase.numbers import argparse_integer as _integer
from gyrobase.numbers import argparse_number as _number
from gyrobase.provenance import package_versions, source_state

from surrogate import BUILTIN, load
from surrogate.errors import SurrogateError
from surrogate.payloads import describe, eval_payload, list_payload
from surrogate.store import StoredSurrogate, SurrogateStore, TrustPolicy, shipped_store

PROG = "python -m surrogate"
_STORE_HELP = ("user store (default $GYROBEAM_STORE, else $XDG_DATA_HOME/gyrobeam/surrogates, i.e. "
               "~/.local/share/gyrobeam/surrogates); built-in and shipped surrogates are found from anywhere")


def _seconds(flag: str, hi: float) -> Any:
    """argparse type: a number of seconds in (0, hi]."""
    number = _number(flag)

    def parse(text: str) -> float:
        value = number(text)
        if not 0.0 < value <= hi:
            raise argparse.ArgumentTypeError(f"{value!r} is out of range; allowed: seconds in (0, {hi:g}]")
        return value
    return parse


def _print_json(payload: Any) -> None:
    print(json.dumps(payload, indent=2, allow_nan=False))


def _load(args: argparse.Namespace, ref: str) -> Any:
    surrogate = load(ref, store=args.store, require_signed=True if args.require_signed else None,
                     trusted_keys=args.trust or None)
    if isinstance(surrogate, StoredSurrogate) and surrogate.signature in ("unsigned", "untrusted signer"):
        state = "not signed" if surrogate.signature == "unsigned" else "signed only by keys not trusted"
        print(f"{PROG}: warning: {surrogate.ref} is {state}; used because signatures are not required "
              "(--require-signed refuses it)", file=sys.stderr)
    return surrogate


FIT_PACKAGES = ("gyrobeam", "numpy", "scipy", "scikit-learn")
"""The distributions whose versions decide a fit (recorded in every fitted surrogate)."""


def _code_provenance() -> dict[str, Any]:
    """A fitted surrogate's code provenance under its document's keys: ``code_version``, ``git_commit``
    (None outside a checkout), ``git_dirty`` (uncommitted changes under ``surrogate/``), ``versions``."""
    state = source_state(Path(__file__).resolve().parent)
    versions = package_versions(FIT_PACKAGES)
    return {"code_version": versions["gyrobeam"], "git_commit": state.commit, "git_dirty": state.dirty,
            "versions": versions}


def _fit(args: argparse.Namespace) -> int:
    from surrogate.campaign import read_campaign
    from surrogate.fit import fit_campaign

    campaign = read_campaign(args.campaign, allow_incomplete=args.allow_incomplete)
    result = fit_campaign(campaign, form=args.form)
    provenance = {"campaign": campaign.provenance(), **_code_provenance(), "fit": result.fit}
    if campaign.device is not None:
        provenance["device"] = campaign.device
    store = SurrogateStore(args.store)
    stored = store.save(args.name, {"model": result.model, "domain": result.domain, "metrics": result.metrics,
                                    "provenance": provenance, "inputs": result.inputs})
    if args.json:
        _print_json({"surrogate": stored.ref, "path": stored.provenance["path"], "device": stored.device,
                     "metrics": result.metrics})
    else:
        print(stored.provenance["path"])
        for output in ("K_N_per_m", "Gamma_N_per_m3"):
            m = result.metrics[output]
            print(f"{stored.ref} {output}: train max rel err {m['train']['max_rel_err']:.3e}, "
                  f"cross-validated max rel err {m['cv']['max_rel_err']:.3e}", file=sys.stderr)
    return 0


def _list(args: argparse.Namespace) -> int:
    user = SurrogateStore(args.store)
    if user.chosen != "the per-user default store":
        user.require_exists()  # a store named explicitly must exist; the default one appears with the first fit
    shipped = shipped_store()
    entries = list_payload(BUILTIN, shipped, user)
    stores = {"shipped": {"path": str(shipped.root)},
              "user": {"path": str(user.root), "chosen": user.chosen, "exists": user.exists()}}
    if args.json:
        _print_json({"stores": stores, "surrogates": entries})
        return 0
    for entry in entries:
        if entry["builtin"]:
            print(f"{entry['name']}@1\tbuilt-in\tZhang et al. 2022, eq. (16)")
            continue
        store = shipped if entry["source"] == "shipped" else user
        for version in entry["versions"]:
            ref = f"{entry['name']}@{version}"
            try:
                doc = store.load(ref).document
                print(f"{ref}\t{entry['source']}\t{doc['model']['form']}\t{doc['created_utc']}\tcampaign "
                      f"{doc['provenance'].get('campaign', {}).get('campaign_id')}")
            except SurrogateError as err:
                print(f"{ref}\t{entry['source']}\tREFUSED: {err}")
    print(f"shipped store: {shipped.root}", file=sys.stderr)
    print(f"user store: {user.root} ({user.chosen}{'' if user.exists() else '; does not exist yet'})", file=sys.stderr)
    return 0


def _device_text(device: dict[str, str]) -> str:
    extra = ", ".join(f"{k} {v}" for k, v in device.items() if k != "name")
    return device["name"] + (f" ({extra})" if extra else "")


def _show(args: argparse.Namespace) -> int:
    surrogate = _load(args, args.ref)
    payload = describe(surrogate)
    if args.json:
        _print_json(payload)
        return 0
    print(f"surrogate: {surrogate.ref} ({payload['source']})")
    print(f"device: {_device_text(surrogate.device)}")
    print("domain: " + ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, (lo, hi) in surrogate.domain.items()))
    if isinstance(surrogate, StoredSurrogate):
        doc = surrogate.document
        print(f"form: {doc['model']['form']}    created: {doc['created_utc']}    "
              f"{surrogate.provenance['document_sha256']}")
        if surrogate.signed_by:
            print(f"signed by: {', '.join(surrogate.signed_by)}")
        print(f"campaign: {doc['provenance'].get('campaign', {}).get('campaign_id')}  "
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
    surrogate = _load(args, args.ref)
    payload = eval_payload(surrogate, args.theta, args.temperature, extrapolate=args.extrapolate,
                           edge_shift_m=args.edge_shift, height_m=args.height)
    if args.json:
        _print_json(payload)
    else:
        axes = "".join(f", {k} = {payload[k]:g}" for k in ("edge_shift_m", "height_m") if k in payload)
        std = (f" (sd {payload['K_std_N_per_m']:.3g} N/m, {payload['Gamma_std_N_per_m3']:.3g} N/m^3)"
               if "K_std_N_per_m" in payload else "")
        print(f"{payload['surrogate']}: theta = {args.theta:g} deg{axes}, T = {args.temperature:g} K: "
              f"K = {payload['K_N_per_m']:.6g} N/m, Gamma = {payload['Gamma_N_per_m3']:.6g} N/m^3{std}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from surrogate.compare import coefficient_rows, compare_surrogates, compare_with_campaign, invariant_rows

    surrogate = _load(args, args.ref)
    if args.against_campaign:
        if args.plot is not None:
            raise SurrogateError("--plot draws a surrogate against another: leave it out with --against-campaign "
                                 "(the figures of a comparison with --against show the campaign's FEM points).")
        campaign = _campaign_of(args, surrogate)
        if campaign is None:
            raise SurrogateError(f"surrogate {surrogate.ref!r} records no campaign directory that exists here; pass "
                                 "--campaign DIR.")
        result = compare_with_campaign(surrogate, campaign, extrapolate=args.extrapolate)
        payload = {**result.to_dict(), "device": surrogate.device}
        reference = None
    else:
        reference = _load(args, args.against)
        result = compare_surrogates(surrogate, reference, extrapolate=args.extrapolate)
        payload = {**result.to_dict(), "coefficients": coefficient_rows(surrogate, reference),
                   "invariants": invariant_rows(surrogate, reference),
                   "devices": {"surrogate": surrogate.device, "against": reference.device}}
    if args.plot is not None and reference is not None:
        payload["figures"] = [str(p) for p in _plots(args, surrogate, reference)]
    if args.json:
        _print_json(payload)
        return 0
    grid = result.grid
    print(f"{result.surrogate} against {result.against} over {result.n_points} points (theta_deg "
          f"{grid['theta_deg'][0]:g}..{grid['theta_deg'][1]:g}, temperature_K {grid['temperature_K'][0]:g}.."
          f"{grid['temperature_K'][1]:g}):")
    print(f"  K:     max rel err {result.K_max_rel_err:.4%} at (theta, T) = {result.K_max_rel_err_at}, "
          f"rms {result.K_rms_rel_err:.4%}")
    print(f"  Gamma: max rel err {result.Gamma_max_rel_err:.4%} at (theta, T) = {result.Gamma_max_rel_err_at}, "
          f"rms {result.Gamma_rms_rel_err:.4%}")
    if payload.get("coefficients"):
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


def _campaign_of(args: argparse.Namespace, surrogate: Any) -> Any:
    """The campaign of ``--campaign DIR``, else the one recorded in a stored surrogate if it exists here, else None."""
    from surrogate.campaign import read_campaign

    campaign_dir = args.campaign
    if campaign_dir is None and isinstance(surrogate, StoredSurrogate):
        recorded = Path(surrogate.document["provenance"]["campaign"]["path"])
        campaign_dir = recorded if (recorded / "manifest.json").is_file() else None
    return read_campaign(campaign_dir) if campaign_dir is not None else None


def _plots(args: argparse.Namespace, surrogate: Any, reference: Any) -> list[Path]:
    from surrogate.plot import force_displacement_plot, stiffness_plot

    campaign = _campaign_of(args, surrogate)
    if campaign is None:
        logging.getLogger(__name__).warning("no campaign directory found: figures show no FEM points "
                                            "(pass --campaign DIR)")
    out = Path(args.plot)
    out.mkdir(parents=True, exist_ok=True)
    stem = surrogate.ref.replace("@", "_v")
    return [force_displacement_plot(surrogate, reference, campaign, out / f"fig06_force_displacement_{stem}.png"),
            stiffness_plot(surrogate, reference, campaign, out / f"fig07_stiffness_{stem}.png")]


def _serve(args: argparse.Namespace) -> int:
    return serve_from_args(args, note="the stiffness endpoints only; 'gyrobeam serve' (same options) adds the "
                                      "dynamics endpoints /v1/regions and /v1/yield")


def serve_from_args(args: argparse.Namespace, app_factory: str | None = None, prepare: Any = None,
                    note: str | None = None) -> int:
    """Run the service the options of :func:`add_serve_options` describe, until SIGINT/SIGTERM (status 0).
    `app_factory` (``module:function``) builds each process's application (default the surrogate
    service's); `prepare(settings, limits)`, if given, checks the caller's own options once the limits are
    known, before the port is bound; `note` is one line on stderr once it serves."""
    from surrogate.limits import Limits, connection_cap
    from surrogate.server import APP_FACTORY, bind, serve
    from surrogate.service import ServiceSettings

    user = SurrogateStore(args.store)
    if user.chosen != "the per-user default store":
        user.require_exists()
    TrustPolicy.from_options(True if args.require_signed else None, args.trust or None)  # fail now, not per request
    settings = ServiceSettings(store=str(user.root), require_signed=True if args.require_signed else None,
                               trusted_keys=tuple(str(Path(p).resolve()) for p in args.trust) if args.trust else None,
                               expose_provenance=args.expose_provenance, allowed_hosts=tuple(args.allowed_host))
    backlog = args.backlog
    limits = Limits(max_connections=connection_cap(args.max_connections), backlog=backlog,
                    request_timeout_s=args.request_timeout, response_timeout_s=args.response_timeout)
    if prepare is not None:
        prepare(settings, limits)
    sock = bind(args.host, args.port, backlog)
    host, port = sock.getsockname()[:2]
    shown_host = f"[{host}]" if ":" in host else host
    print(f"serving built-in, shipped and user store {user.root} ({user.chosen}) with {args.workers} worker(s), "
          f"at most {limits.max_connections} connections each, backlog {backlog}, on http://{shown_host}:{port}",
          flush=True)
    if note is not None:
        print(f"{PROG} serve: {note}", file=sys.stderr, flush=True)
    serve(settings, sock, limits, workers=args.workers, access_log=not args.no_access_log,
          max_restarts=args.max_restarts, app_factory=app_factory or APP_FACTORY)
    return 0


def _keygen(args: argparse.Namespace) -> int:
    from surrogate.signing import generate_keypair

    private, public, kid = generate_keypair(args.out)
    print(json.dumps({"private_key": str(private), "public_key": str(public), "key_id": kid}) if args.json
          else f"{kid}\nprivate key (keep it secret, mode 0600): {private}\npublic key (give to verifiers): {public}")
    return 0


def _sign(args: argparse.Namespace) -> int:
    from surrogate.signing import load_private_key

    exact, kid = SurrogateStore(args.store).sign(args.ref, load_private_key(args.key))
    print(f"{exact}: signed by {kid}")
    return 0


def _verify(args: argparse.Namespace) -> int:
    surrogate = load(args.ref, store=args.store, require_signed=True, trusted_keys=args.trust)
    if not isinstance(surrogate, StoredSurrogate):
        print(f"{surrogate.ref}: built-in, part of the installed code (no signature to check)")
        return 0
    if surrogate.source != "user":
        print(f"{surrogate.ref}: shipped, signature verified with the project key "
              f"{', '.join(surrogate.signed_by)} (docs/guide/surrogates.rst, 'Trust model')")
        return 0
    print(f"{surrogate.ref}: signature verified, signed by {', '.join(surrogate.signed_by)}")
    return 0


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    parser = ArgumentParser(prog=prog, description="Versioned stiffness surrogates K(θ, T), Γ(θ, T).")
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_versions(FIT_PACKAGES)['gyrobeam']}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, func: Any, help_text: str, example: str, ref: bool = False,
            trust: bool = False) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=f"{help_text[0].upper()}{help_text[1:]}. Example: "
                                                             f"{PROG} {example}")
        if ref:
            p.add_argument("ref", help="NAME[@VERSION] (VERSION: N, vNNNN or latest), or zhang2022")
        if trust:
            add_store_options(p)
        else:
            p.add_argument("--store", type=Path, default=None, help=_STORE_HELP)
        p.set_defaults(func=func)
        return p

    p = add("fit", _fit, "fit a campaign's stiffness table and store it as the next version of NAME in the user store "
                         "(--store, else $GYROBEAM_STORE, else the per-user data directory); the new version records "
                         "the campaign's device. Takes about a second",
            "fit data/campaigns/paper-results --name my-fit --store out/store")
    p.add_argument("campaign", type=Path, help="campaign directory (manifest.json, stiffness.csv, forces.csv)")
    p.add_argument("--name", required=True, help="surrogate name (letters, digits, '-', '_'; not a built-in or "
                                                 "shipped name)")
    p.add_argument("--form", choices=("paper", "polynomial", "gp"), default="paper",
                   help="paper: K=(a+bT)(cubic in θ), Γ=(a+bT)(linear in θ); polynomial: scikit-learn "
                        "polynomial features with cross-validated degree over every input of the campaign; gp: a "
                        "Gaussian process (anisotropic kernel) with a predictive standard deviation (default: paper)")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="fit a campaign whose manifest says cases are pending or failed (default: refuse)")
    p.add_argument("--json", action="store_true", help="print the new reference, path and metrics as JSON")

    p = add("list", _list, "list built-in, shipped and user-store surrogates (which store each is in)", "list")
    p.add_argument("--json", action="store_true", help="print one JSON object (default: a table)")

    p = add("show", _show, "show one surrogate version (device, domain, model, provenance)", "show fem-paper@1",
            ref=True, trust=True)
    p.add_argument("--json", action="store_true", help="print the document as JSON (default: a summary)")

    p = add("eval", _eval, "evaluate K [N/m] and Γ [N/m³] at one (θ, T) point",
            "eval fem-paper@1 --theta 1 --temperature 330", ref=True, trust=True)
    p.add_argument("--theta", type=_number("--theta"), required=True, help="inclination θ in degrees")
    p.add_argument("--temperature", type=_number("--temperature"), required=True, help="temperature T in kelvin")
    p.add_argument("--edge-shift", type=_number("--edge-shift"), default=None, metavar="M",
                   help="process edge shift in m, for a surrogate over it (a negative one as --edge-shift=-1e-7; "
                        "default: none, which a surrogate over it refuses)")
    p.add_argument("--height", type=_number("--height"), default=None, metavar="M",
                   help="process device-layer thickness in m, for a surrogate over it (default: none, which a "
                        "surrogate over it refuses)")
    p.add_argument("--extrapolate", action="store_true",
                   help="allow a point outside the validity domain, with a warning (default: refuse)")
    p.add_argument("--json", action="store_true", help="print one JSON object (default: two lines)")

    p = add("compare", _compare, "compare with another surrogate, or with its own campaign's FEM points, on the "
                                 "device's domain (max and RMS relative differences of K and Γ)",
            "compare fem-paper@1 --against zhang2022 --plot out/figs", ref=True, trust=True)
    p.add_argument("--against", default="zhang2022",
                   help="reference surrogate, compared on a 51 x 13 grid over the surrogate's domain cut to the "
                        "reference's (default zhang2022)")
    p.add_argument("--against-campaign", action="store_true",
                   help="compare with the FEM points of the surrogate's own campaign (or --campaign DIR) instead "
                        "(default: with --against)")
    p.add_argument("--plot", type=output_dir, metavar="DIR",
                   help="also write figures like the paper's Figs. 6 and 7 to DIR (default: none)")
    p.add_argument("--campaign", type=Path, metavar="DIR",
                   help="campaign for the figures' FEM points (default: the one recorded in the surrogate)")
    p.add_argument("--extrapolate", action="store_true",
                   help="allow grid points outside a domain (default: refuse)")
    p.add_argument("--json", action="store_true", help="print one JSON object (default: a table)")

    p = add("serve", _serve, "serve the surrogates as a read-only JSON HTTP API (FastAPI on uvicorn; see /docs and "
                             "/openapi.json; stop with Ctrl-C); 'gyrobeam serve' adds the dynamics endpoints",
            "serve --host 127.0.0.1 --port 8750", trust=True)
    add_serve_options(p)

    p = sub.add_parser("keygen", help="write a new Ed25519 key pair KEY (private, mode 0600) and KEY.pub",
                       description="Write a new Ed25519 key pair for signing surrogate versions: KEY (PKCS#8 PEM, "
                                   "mode 0600, keep it secret) and KEY.pub (give it to whoever verifies). The same "
                                   "files come from: openssl genpkey -algorithm ed25519 -out KEY && openssl pkey -in "
                                   "KEY -pubout -out KEY.pub. Example: python -m surrogate keygen --out team.key")
    p.add_argument("--out", type=output_file, required=True, metavar="KEY", help="private key file to create")
    p.add_argument("--json", action="store_true", help="print the two paths as JSON (default: one per line)")
    p.set_defaults(func=_keygen)

    p = add("sign", _sign, "sign a user-store version with an Ed25519 private key (adds its SIGNATURES line)",
            "sign my-fit@1 --key team.key --store out/store", ref=True)
    p.add_argument("--key", type=Path, required=True, metavar="KEY", help="private key (from keygen)")

    p = add("verify", _verify, "check a user-store version's signature against trusted public keys",
            "verify my-fit@1 --trust team.key.pub --store out/store", ref=True)
    p.add_argument("--trust", type=Path, action="append", required=True, metavar="KEY.pub",
                   help="trusted Ed25519 public key (repeatable)")
    return parser


def add_store_options(p: argparse.ArgumentParser) -> None:
    """``--store``, ``--require-signed`` and ``--trust``: the user store and its signature policy."""
    p.add_argument("--store", type=Path, default=None, help=_STORE_HELP)
    p.add_argument("--require-signed", action="store_true",
                   help="refuse user-store versions not signed by a --trust key (default "
                        "$GYROBEAM_REQUIRE_SIGNED=1)")
    p.add_argument("--trust", type=Path, action="append", default=[], metavar="KEY.pub",
                   help="Ed25519 public key whose signatures are accepted (repeatable; default "
                        "$GYROBEAM_TRUSTED_KEYS)")


def add_serve_options(p: argparse.ArgumentParser) -> None:
    """The options of ``serve`` beside the store's (:func:`add_store_options`): address, processes and
    the connection limits (:mod:`surrogate.limits`), read by :func:`serve_from_args`."""
    from surrogate.limits import (ACCEPT_BATCH, ACCEPT_BURSTS, DEFAULT_BACKLOG, DEFAULT_MAX_RESTARTS, FD_RESERVE,
                                  RESTART_WINDOW_S)

    p.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1)")
    p.add_argument("--port", type=_integer("--port", 0, 65535), default=8000,
                   help="port (default 8000; 0 picks a free port)")
    p.add_argument("--workers", type=_integer("--workers", 1, 64), default=1,
                   help="server processes sharing the port, 1-64 (default 1)")
    p.add_argument("--max-restarts", type=_integer("--max-restarts", 0, 1000), default=DEFAULT_MAX_RESTARTS,
                   help=f"with --workers > 1: worker restarts within {RESTART_WINDOW_S:.0f} s before the service stops "
                        f"and exits 1 (default {DEFAULT_MAX_RESTARTS}; 0: any worker death stops it)")
    p.add_argument("--max-connections", type=_integer("--max-connections", 1, 1_000_000), default=None,
                   help=f"open connections per process (default 4096, at most ulimit -n minus "
                        f"{ACCEPT_BURSTS * ACCEPT_BATCH + FD_RESERVE}); "
                        "at the cap the longest-waiting idle or slow connection is closed, else 503")
    p.add_argument("--backlog", type=_integer("--backlog", 1, 65535), default=DEFAULT_BACKLOG,
                   help=f"listen backlog (default {DEFAULT_BACKLOG}; the kernel caps it at net.core.somaxconn)")
    p.add_argument("--request-timeout", type=_seconds("--request-timeout", 3600.0), default=10.0, metavar="SECONDS",
                   help="a whole request must arrive within this time, however slowly it trickles (default 10)")
    p.add_argument("--response-timeout", type=_seconds("--response-timeout", 3600.0), default=30.0, metavar="SECONDS",
                   help="a client must take its answer within this time (default 30)")
    p.add_argument("--allowed-host", action="append", default=[], metavar="HOST",
                   help="answer only requests whose Host header names HOST (repeatable; default any)")
    p.add_argument("--expose-provenance", action="store_true",
                   help="include full documents (campaign paths, git commits, library versions) in answers "
                        "(default: none of them)")
    p.add_argument("--no-access-log", action="store_true",
                   help="no access-log line per request (default: one line per request on stderr)")


def main(argv: Sequence[str] | None = None, prog: str = PROG) -> int:
    """``python -m surrogate ...``: the exit status (gyrobase.cli: 0 ok, 1 refused, 2 usage, 130 interrupted)."""
    return run(build_parser(prog), argv, errors=(SurrogateError, GyrobaseError, OSError))
