"""A versioned, write-once store of fitted stiffness surrogates.

Layout (default root ``./data/surrogates``)::

    ROOT/NAME/vNNNN/surrogate.json   the document (schema ``gyrobeam/surrogate``, schema_version 1)
    ROOT/NAME/vNNNN/SHA256SUMS       ``<sha256>  surrogate.json`` (``sha256sum -c`` format)

A version directory appears atomically (written in a temporary directory, then renamed) and is never
edited: its files are made read-only. Every load recomputes the sha256 of ``surrogate.json`` and
refuses a file that does not match, then refuses unknown schemas and schema versions by name.
References are ``NAME``, ``NAME@latest`` (both resolve to the highest version, recorded exactly),
``NAME@N`` or ``NAME@vNNNN``. Names and versions are validated before any path is built, so a reference
can never reach a file outside the store.
"""

from __future__ import annotations

import copy
import datetime as _dt
import hashlib
import json
import os
import re
import tempfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from surrogate.base import StiffnessSurrogate
from surrogate.errors import (IntegrityError, InvalidReferenceError, SchemaVersionError, SurrogateError,
                              UnknownSurrogateError)
from surrogate.forms import INPUTS, OUTPUTS, evaluate_model, validate_model

SCHEMA = "gyrobeam/surrogate"
SCHEMA_VERSION = 1
SUPPORTED_SCHEMA_VERSIONS = (1,)
DOCUMENT = "surrogate.json"
CHECKSUMS = "SHA256SUMS"
DEFAULT_STORE = Path("data") / "surrogates"
#: Names reserved for built-in surrogates (cannot be stored).
RESERVED_NAMES = frozenset({"zhang2022"})

# ASCII only: "\d" (and int()) would also take other scripts' digits, e.g. "\u0661" (ARABIC-INDIC ONE) as 1.
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}", re.ASCII)
_VERSION_DIR = re.compile(r"v([0-9]{4,})", re.ASCII)
_VERSION_REF = re.compile(r"v?([0-9]{1,9})", re.ASCII)
_REQUIRED = ("schema", "schema_version", "name", "version", "created_utc", "inputs", "outputs", "model",
             "domain", "metrics", "provenance")


def validate_name(name: str) -> str:
    """Return `name` if it is a valid surrogate name, else raise :class:`InvalidReferenceError`."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise InvalidReferenceError(f"Invalid surrogate name {name!r}: use 1-64 letters, digits, '-' or '_', "
                                    "starting with a letter or digit.")
    return name


def parse_version(text: str) -> int | None:
    """Parse ``"latest"`` or ``""`` (→ None), ``"3"``, ``"v3"`` or ``"v0003"`` (→ 3), ASCII digits only;
    raise :class:`InvalidReferenceError` on anything else. The one version parser of the package
    (built-in and stored surrogates, Python API, CLI and HTTP service)."""
    if text in ("", "latest"):
        return None
    match = _VERSION_REF.fullmatch(text) if isinstance(text, str) else None
    if not match or int(match.group(1)) < 1:
        raise InvalidReferenceError(f"Invalid surrogate version {text!r}: use 'latest', a positive integer "
                                    "or vNNNN.")
    return int(match.group(1))


def parse_ref(ref: str) -> tuple[str, int | None]:
    """Split ``"NAME[@VERSION]"`` into (name, version or None for latest)."""
    if not isinstance(ref, str):
        raise InvalidReferenceError(f"A surrogate reference must be a string 'NAME[@VERSION]'; got {ref!r}.")
    name, _, version = ref.partition("@")
    return validate_name(name), parse_version(version)


def _sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z")


class StoredSurrogate(StiffnessSurrogate):
    """A surrogate loaded from the store (or built in memory from a document), evaluated with numpy.

    Attributes
    ----------
    ref : str
        The exact reference ``"NAME@N"`` (``latest`` already resolved).
    domain : dict
        ``{"theta_deg": (lo, hi), "temperature_K": (lo, hi)}`` in degrees and kelvin.
    provenance : dict
        The document's provenance plus ``requested`` (the reference as asked), ``path`` and
        ``document_sha256``.
    document : dict
        A copy of the full surrogate document.
    """

    def __init__(self, document: Mapping[str, Any], *, requested: str | None = None,
                 path: Path | None = None, document_sha256: str | None = None) -> None:
        self.document = copy.deepcopy(dict(document))
        self.name = str(document["name"])
        self.version = int(document["version"])
        self.ref = f"{self.name}@{self.version}"
        self.domain = {k: (float(lo), float(hi)) for k, (lo, hi) in document["domain"].items()}
        self.provenance = {**copy.deepcopy(document["provenance"]), "requested": requested or self.ref,
                           "path": str(path) if path else None, "document_sha256": document_sha256}
        self._model = self.document["model"]

    @property
    def form(self) -> str:
        """The model form, ``"separable-polynomial"`` or ``"standardized-polynomial"``."""
        return str(self._model["form"])

    def _evaluate(self, theta_deg: NDArray[np.float64],
                  temperature_K: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return evaluate_model(self._model, theta_deg, temperature_K)


def validate_document(document: Any, where: str) -> dict[str, Any]:
    """Check a parsed surrogate document: schema first (refused by name), then keys and shapes.

    Raises
    ------
    SchemaVersionError
        If the schema is not ``gyrobeam/surrogate``, the schema_version is not supported, or the
        document lacks required keys or has malformed blocks.
    """
    if not isinstance(document, dict):
        raise SchemaVersionError(f"{where}: expected a JSON object, got {type(document).__name__}.")
    if document.get("schema") != SCHEMA:
        raise SchemaVersionError(f"{where} has schema {document.get('schema')!r}; this package reads {SCHEMA!r}.")
    found = document.get("schema_version")
    if found not in SUPPORTED_SCHEMA_VERSIONS or isinstance(found, bool):
        raise SchemaVersionError(f"{where} has schema_version {found!r}; this package reads schema "
                                 f"{SCHEMA!r} versions {list(SUPPORTED_SCHEMA_VERSIONS)}. Upgrade gyrobeam or "
                                 "refit the surrogate.")
    missing = [k for k in _REQUIRED if k not in document]
    if missing:
        raise SchemaVersionError(f"{where} lacks required key(s) {missing}.")
    if list(document["inputs"]) != list(INPUTS) or list(document["outputs"]) != list(OUTPUTS):
        raise SchemaVersionError(f"{where}: inputs/outputs must be {list(INPUTS)} / {list(OUTPUTS)}; got "
                                 f"{document['inputs']} / {document['outputs']}.")
    domain = document["domain"]
    if (not isinstance(domain, dict) or sorted(domain) != sorted(INPUTS)
            or any(len(v) != 2 or not v[0] <= v[1] for v in domain.values())):
        raise SchemaVersionError(f"{where}: domain must map {list(INPUTS)} to [lo, hi]; got {domain!r}.")
    validate_model(document["model"], where)
    return document


class SurrogateStore:
    """The directory tree of stored surrogate versions.

    Parameters
    ----------
    root : path, optional
        Store directory (default ``./data/surrogates``, relative to the working directory).

    Examples
    --------
    >>> import tempfile
    >>> SurrogateStore(tempfile.mkdtemp()).names()
    []
    """

    def __init__(self, root: str | Path | None = None) -> None:
        self.root = Path(root) if root is not None else DEFAULT_STORE

    # ------------------------------------------------------------------ listing and resolving
    def names(self) -> list[str]:
        """Names with at least one complete version, sorted."""
        if not self.root.is_dir():
            return []
        return sorted(p.name for p in self.root.iterdir() if _NAME.fullmatch(p.name) and self.versions(p.name))

    def versions(self, name: str) -> list[int]:
        """Complete versions (directories holding both files) of `name`, ascending."""
        directory = self.root / validate_name(name)
        if not directory.is_dir():
            return []
        found = []
        for p in directory.iterdir():
            match = _VERSION_DIR.fullmatch(p.name)
            if match and (p / DOCUMENT).is_file() and (p / CHECKSUMS).is_file():
                found.append(int(match.group(1)))
        return sorted(found)

    def resolve(self, ref: str) -> tuple[str, int]:
        """Resolve ``NAME[@VERSION]`` to (name, exact version).

        Raises
        ------
        UnknownSurrogateError
            If the name has no versions or the version does not exist.
        """
        name, version = parse_ref(ref)
        versions = self.versions(name)
        if not versions:
            raise UnknownSurrogateError(f"No surrogate named {name!r} in store {self.root}; stored: {self.names()}.")
        if version is None:
            return name, versions[-1]
        if version not in versions:
            raise UnknownSurrogateError(f"Surrogate {name!r} has no version {version} in store {self.root}; "
                                        f"versions: {versions}.")
        return name, version

    def version_dir(self, name: str, version: int) -> Path:
        """``ROOT/NAME/vNNNN`` (validated name; no filesystem access)."""
        return self.root / validate_name(name) / f"v{int(version):04d}"

    # ------------------------------------------------------------------ reading
    def read_document(self, name: str, version: int) -> tuple[dict[str, Any], Path, str]:
        """Read, integrity-check and validate one version; return (document, path, sha256 hex).

        Raises
        ------
        IntegrityError
            If ``surrogate.json`` does not match the sha256 recorded in ``SHA256SUMS``.
        SchemaVersionError
            If the schema or schema_version is unknown, or the document is malformed.
        """
        directory = self.version_dir(name, version)
        path = directory / DOCUMENT
        raw = path.read_bytes()
        recorded = self._recorded_sha256(directory / CHECKSUMS)
        actual = _sha256_hex(raw)
        if recorded != actual:
            raise IntegrityError(f"integrity check failed for {path}: its sha256 is {actual}, but {CHECKSUMS} "
                                 f"records {recorded}. The stored surrogate was modified or corrupted; refusing "
                                 "to load it (versions are write-once: refit to a new version instead).")
        try:
            document = json.loads(raw)
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise SchemaVersionError(f"{path} is not valid JSON: {err}.") from None
        validate_document(document, str(path))
        if document["name"] != name or document["version"] != version:
            raise IntegrityError(f"integrity check failed for {path}: it claims to be "
                                 f"{document['name']}@{document['version']}, but is stored as {name}@{version}.")
        return document, path, actual

    @staticmethod
    def _recorded_sha256(path: Path) -> str:
        try:
            lines = path.read_text(encoding="ascii").splitlines()
        except (OSError, UnicodeDecodeError) as err:
            raise IntegrityError(f"integrity check failed: cannot read {path}: {err}.") from None
        for line in lines:
            digest, _, file_name = line.partition("  ")
            if file_name == DOCUMENT and re.fullmatch(r"[0-9a-f]{64}", digest):
                return digest
        raise IntegrityError(f"integrity check failed: {path} records no sha256 for {DOCUMENT}.")

    def load(self, ref: str) -> StoredSurrogate:
        """Load ``NAME[@VERSION]``; ``latest`` (or no version) resolves to, and records, the exact version."""
        name, version = self.resolve(ref)
        document, path, digest = self.read_document(name, version)
        return StoredSurrogate(document, requested=ref, path=path, document_sha256="sha256:" + digest)

    # ------------------------------------------------------------------ writing (once)
    def save(self, name: str, body: Mapping[str, Any]) -> StoredSurrogate:
        """Write `body` (``model``, ``domain``, ``metrics``, ``provenance``) as the next version of `name`.

        The version number and creation time are assigned here; an existing version is never touched.

        Raises
        ------
        InvalidReferenceError
            If `name` is invalid or reserved for a built-in surrogate.
        SchemaVersionError
            If the assembled document does not validate.
        """
        validate_name(name)
        if name in RESERVED_NAMES:
            raise InvalidReferenceError(f"The surrogate name {name!r} is reserved for a built-in surrogate; "
                                        "choose another --name.")
        directory = self.root / name
        directory.mkdir(parents=True, exist_ok=True)
        for _attempt in range(100):
            existing = [int(m.group(1)) for p in directory.iterdir() if (m := _VERSION_DIR.fullmatch(p.name))]
            version = max(existing, default=0) + 1
            document = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "name": name, "version": version,
                        "created_utc": _utc_now(), "inputs": list(INPUTS), "outputs": list(OUTPUTS),
                        **{k: copy.deepcopy(body[k]) for k in ("model", "domain", "metrics", "provenance")}}
            validate_document(document, f"new surrogate {name}@{version}")
            raw = (json.dumps(document, indent=2, allow_nan=False) + "\n").encode("utf-8")
            staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=directory))
            (staging / DOCUMENT).write_bytes(raw)
            (staging / CHECKSUMS).write_text(f"{_sha256_hex(raw)}  {DOCUMENT}\n", encoding="ascii")
            for f in (DOCUMENT, CHECKSUMS):
                os.chmod(staging / f, 0o444)
            os.chmod(staging, 0o755)  # mkdtemp makes it 0o700; a store is shared read-only
            target = self.version_dir(name, version)
            try:
                if target.exists():
                    raise FileExistsError(target)
                os.rename(staging, target)  # atomic; fails if a concurrent writer took this number
            except OSError:
                for f in (DOCUMENT, CHECKSUMS):
                    os.chmod(staging / f, 0o644)
                    (staging / f).unlink()
                staging.rmdir()
                continue
            return self.load(f"{name}@{version}")
        raise SurrogateError(f"Could not allocate a new version of {name!r} in {directory} after 100 attempts.")
