"""The durable per-case store inside a campaign directory.

Layout (all plain JSON, each written atomically: temp file, fsync, ``os.replace``)::

    DIR/plan.json            every case key of the campaign (written once, at the first run)
    DIR/campaign.json        the normalised config document (written once)
    DIR/cases/<key>.json     one finished case (schema "gyrobeam/campaign-case")
    DIR/failed/<key>.json    one failed case with its error (removed when a retry succeeds)
    DIR/runs/<utc>-<pid>.json  one summary per invocation of ``run``
    DIR/.lock                held (POSIX record lock) by the one running coordinator

Only the coordinating process writes here, so a SIGKILL at any moment leaves whole files only
(at worst a stray ``.*.tmp``, ignored and removed by the next run).
"""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path
from typing import Any

from fem.campaign.config import canonical_json, sha256_hex
from fem.campaign.errors import CampaignError, StoreConflictError

__all__ = ["CASE_SCHEMA", "FAILURE_SCHEMA", "CaseStore", "write_json_atomic", "read_json"]

CASE_SCHEMA = "gyrobeam/campaign-case"
FAILURE_SCHEMA = "gyrobeam/campaign-failure"


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write `obj` as JSON to `path` so readers see either the old file or the whole new one."""
    write_bytes_atomic(path, (json.dumps(obj, indent=1, sort_keys=True, allow_nan=False) + "\n").encode())


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Atomically replace `path` by `data` (temp file in the same directory, fsync, os.replace)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    try:  # make the rename itself durable (best effort; not every filesystem allows it)
        dir_fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    except OSError:
        pass


def read_json(path: Path, *, schema: str, versions: tuple[int, ...] = (1,)) -> dict:
    """Read a JSON document and check its ``schema`` and ``schema_version``."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CampaignError(f"{path} does not exist; is this a campaign directory written by 'campaign run'?") from None
    except (OSError, ValueError) as err:
        raise CampaignError(f"Cannot read {path}: {err}.") from None
    if not isinstance(doc, dict) or doc.get("schema") != schema:
        raise CampaignError(f"{path} is not a {schema!r} document (schema {doc.get('schema') if isinstance(doc, dict) else None!r}).")
    if doc.get("schema_version") not in versions:
        raise CampaignError(f"{path} has schema_version {doc.get('schema_version')!r}; this reader knows {list(versions)}.")
    return doc


class CaseStore:
    """Finished and failed cases of one campaign directory, one JSON file per case key."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.cases_dir = self.root / "cases"
        self.failed_dir = self.root / "failed"
        self.runs_dir = self.root / "runs"
        self._lock_fh = None

    # -- layout --------------------------------------------------------------------------------
    def create(self) -> None:
        """Create the directory layout (idempotent) and remove temp files left by killed runs."""
        for d in (self.root, self.cases_dir, self.failed_dir, self.runs_dir):
            d.mkdir(parents=True, exist_ok=True)
        for d in (self.root, self.cases_dir, self.failed_dir, self.runs_dir):
            for tmp in d.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)

    def lock(self) -> None:
        """Take the directory's run lock, or raise if another coordinator holds it.

        A POSIX record lock: released by the kernel when the process dies (even by SIGKILL) and,
        unlike ``flock``, not inherited by forked worker processes.
        """
        fh = open(self.root / ".lock", "a+b")
        try:
            fcntl.lockf(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            raise StoreConflictError(f"Another 'campaign run' is writing {self.root}; wait for it or use another --out.") from None
        self._lock_fh = fh

    def unlock(self) -> None:
        if self._lock_fh is not None:
            fcntl.lockf(self._lock_fh, fcntl.LOCK_UN)
            self._lock_fh.close()
            self._lock_fh = None

    # -- queries -------------------------------------------------------------------------------
    def done_keys(self) -> set[str]:
        return _keys_in(self.cases_dir)

    def failed_keys(self) -> set[str]:
        return _keys_in(self.failed_dir)

    def read_case(self, key: str) -> dict:
        """Read a finished case and check that its stored identity still hashes to its key."""
        path = self.cases_dir / f"{key}.json"
        doc = read_json(path, schema=CASE_SCHEMA)
        if doc.get("key") != key or sha256_hex(canonical_json(doc.get("identity"))) != key:
            raise CampaignError(f"{path} is corrupt: its identity does not hash to its key; delete it and rerun.")
        return doc

    def read_failure(self, key: str) -> dict:
        return read_json(self.failed_dir / f"{key}.json", schema=FAILURE_SCHEMA)

    # -- writes --------------------------------------------------------------------------------
    def write_case(self, key: str, identity: dict, result: dict, provenance: dict) -> None:
        write_json_atomic(self.cases_dir / f"{key}.json", {
            "schema": CASE_SCHEMA, "schema_version": 1, "key": key, "identity": identity,
            "result": result, "provenance": provenance,
        })
        (self.failed_dir / f"{key}.json").unlink(missing_ok=True)

    def write_failure(self, key: str, identity: dict, error: dict) -> None:
        write_json_atomic(self.failed_dir / f"{key}.json", {
            "schema": FAILURE_SCHEMA, "schema_version": 1, "key": key, "identity": identity, **error,
        })


def _keys_in(directory: Path) -> set[str]:
    if not directory.is_dir():
        return set()
    return {p.stem for p in directory.glob("*.json") if not p.name.startswith(".")}
