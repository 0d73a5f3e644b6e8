"""Download CMU MoCap trials (ASF + AMC) from the database's ``subjects/NN/`` layout.

``fetch("35_01")`` gets ``<base>/subjects/35/35.asf`` and ``.../35_01.amc``,
verifies them (known SHA-256 where we have it, and always that they parse),
and caches them under ``dest``; a cached, verified copy is not downloaded
again. Files are written atomically: a failed download leaves nothing behind.
"""

from __future__ import annotations

import hashlib
import os
import re
import urllib.error
import urllib.request
from pathlib import Path

from gaitevo.errors import GaitevoError, InputFormatError

DEFAULT_BASE_URL = "http://mocap.cs.cmu.edu"
#: SHA-256 of files whose public copies we know byte for byte.
KNOWN_SHA256 = {
    "35.asf": "2a8e2eda3c0d7d828566b2a9a8ab36b2b8b3864110574e8b73c8f069fded416c",
    "35_01.amc": "0743f4ea48e7e199cd56b2810b5ce81f8ede08d32ff79aa4e363c44cc4fe33aa",
}


def default_cache() -> Path:
    return Path(os.environ.get("GAITEVO_CACHE", Path.home() / ".cache" / "gaitevo")) / "cmu"


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _download(url: str, dest: Path, timeout_s: float) -> None:
    tmp = dest.with_name(dest.name + ".part")
    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as r, open(tmp, "wb") as f:
            while block := r.read(1 << 16):
                f.write(block)
    except (urllib.error.URLError, OSError, TimeoutError) as e:
        tmp.unlink(missing_ok=True)
        reason = getattr(e, "reason", None) or getattr(e, "code", None) or e
        raise GaitevoError(f"download failed: {reason}", url) from None
    os.replace(tmp, dest)


def fetch(trial: str, dest: str | os.PathLike | None = None, base_url: str = DEFAULT_BASE_URL,
          timeout_s: float = 60.0) -> tuple[Path, Path]:
    """Fetch trial ``"SS_TT"`` (subject, trial); returns ``(asf_path, amc_path)``."""
    from gaitevo.mocap.asf import read_amc, read_asf
    m = re.fullmatch(r"(\d{1,3})_(\d{1,3})", trial)
    if not m:
        raise GaitevoError(f"trial must look like 35_01, got {trial!r}")
    subject = m.group(1).zfill(2)
    trial = f"{subject}_{m.group(2).zfill(2)}"
    dest = Path(dest) if dest is not None else default_cache()
    dest.mkdir(parents=True, exist_ok=True)
    base = base_url.rstrip("/")
    out = []
    for name in (f"{subject}.asf", f"{trial}.amc"):
        path = dest / name
        if path.exists() and KNOWN_SHA256.get(name) in (None, _sha(path)):
            out.append(path)
            continue
        _download(f"{base}/subjects/{subject}/{name}", path, timeout_s)
        if name in KNOWN_SHA256 and _sha(path) != KNOWN_SHA256[name]:
            bad = path.with_name(path.name + ".bad")
            os.replace(path, bad)
            raise InputFormatError(f"SHA-256 mismatch (kept as {bad.name})", path)
        out.append(path)
    asf, amc = out
    try:
        read_amc(amc, read_asf(asf))
    except InputFormatError:
        for p in out:
            if p.name not in KNOWN_SHA256:
                p.unlink(missing_ok=True)
        raise
    return asf, amc
