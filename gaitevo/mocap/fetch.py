"""Download CMU MoCap trials (ASF + AMC) into the data cache, from the site's layout.

``fetch("35_01")`` gets ``<base>/subjects/35/35.asf`` and ``.../35_01.amc`` over
https into the user cache's ``cmu/`` folder (:func:`gaitevo.mocap.data.cache_dir`),
where ``cmu:35_01`` then finds them. Each file is checked (its known SHA-256
where we have one, its length against the server's, and that it parses), written
to a temporary name and renamed when complete, so a failed download leaves
nothing behind; a cached, verified copy is not downloaded again. Offline, one
line says which files to put where by hand.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
import urllib.error
import urllib.request
from pathlib import Path

from gaitevo.errors import GaitevoError, InputFormatError

DEFAULT_BASE_URL = "https://mocap.cs.cmu.edu"
#: SHA-256 of files whose public copies we know byte for byte.
KNOWN_SHA256 = {
    "35.asf": "2a8e2eda3c0d7d828566b2a9a8ab36b2b8b3864110574e8b73c8f069fded416c",
    "35_01.amc": "0743f4ea48e7e199cd56b2810b5ce81f8ede08d32ff79aa4e363c44cc4fe33aa",
    "16.asf": "2323f876564610f84bfbec9b90b8ebffb57515673b7f4a45b0fb0849af465bdb",
    "16_15.amc": "0873a7753a04c34de2a94dc768b61ef4ed8395f0bd351c2019864b16883b0f89",
}


def default_dest() -> Path:
    from gaitevo.mocap.data import cache_dir
    return cache_dir() / "cmu"


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _download(url: str, dest: Path, timeout_s: float, progress: bool = True) -> None:
    from tqdm import tqdm
    tmp = dest.with_name(dest.name + ".part")
    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as r, open(tmp, "wb") as f:
            total = int(r.headers.get("Content-Length") or 0)
            got = 0
            with tqdm(total=total or None, unit="B", unit_scale=True, desc=dest.name,
                      disable=not progress, file=sys.stderr, leave=False) as bar:
                while block := r.read(1 << 16):
                    f.write(block)
                    got += len(block)
                    bar.update(len(block))
        if total and got != total:
            raise OSError(f"got {got} of {total} bytes")
    except (urllib.error.URLError, OSError, TimeoutError, ValueError) as e:
        tmp.unlink(missing_ok=True)
        if isinstance(e, urllib.error.HTTPError):
            raise GaitevoError(f"download failed: HTTP {e.code}", url) from None
        reason = getattr(e, "reason", None) or e
        raise _Offline(str(reason)) from None
    os.replace(tmp, dest)


class _Offline(Exception):
    pass


def fetch(trial: str, dest: str | os.PathLike | None = None, base_url: str = DEFAULT_BASE_URL,
          timeout_s: float = 60.0, progress: bool = True) -> tuple[Path, Path]:
    """Fetch trial ``"SS_TT"`` (subject, trial); returns ``(asf_path, amc_path)``."""
    from gaitevo.mocap.asf import read_amc, read_asf
    m = re.fullmatch(r"(?:cmu:)?(\d{1,3})_(\d{1,3})", trial)
    if not m:
        raise GaitevoError(f"trial must look like 35_01, got {trial!r}")
    if not (0 < timeout_s <= 3600):
        raise GaitevoError(f"--timeout {timeout_s:g}: must be in (0, 3600] s")
    subject = m.group(1).zfill(2)
    trial = f"{subject}_{m.group(2).zfill(2)}"
    dest = Path(dest).expanduser() if dest is not None else default_dest()
    made = not dest.exists()
    dest.mkdir(parents=True, exist_ok=True)
    base = base_url.rstrip("/")
    out, fetched = [], []
    try:
        for name in (f"{subject}.asf", f"{trial}.amc"):
            path = dest / name
            if path.exists() and KNOWN_SHA256.get(name) in (None, _sha(path)):
                out.append(path)
                continue
            try:
                _download(f"{base}/subjects/{subject}/{name}", path, timeout_s, progress)
            except _Offline as e:
                raise GaitevoError(
                    f"cannot reach {base} ({e}); download subjects/{subject}/{subject}.asf "
                    f"and {trial}.amc from mocap.cs.cmu.edu by hand into {dest} (or a folder "
                    "named in GAITEVO_DATA); then cmu:" + trial + " finds them") from None
            fetched.append(path)
            if name in KNOWN_SHA256 and _sha(path) != KNOWN_SHA256[name]:
                raise InputFormatError("SHA-256 differs from the published file's", path)
            out.append(path)
        asf, amc = out
        read_amc(amc, read_asf(asf))
    except GaitevoError:
        for p in fetched:
            p.unlink(missing_ok=True)
        if made and not any(dest.iterdir()):
            dest.rmdir()
        raise
    return asf, amc
