"""Where the physics' numba kernels keep their compiled code: one directory per version of the source.

numba checks a cached function against its own source file only. A cached kernel that calls
kernels of other modules keeps the code of those callees as it was when it was compiled: the
scene's force pass (physics.force_terms.scene_pass) compiles every effect's term kernel into
itself, and the Newton core compiles the force pass. After a change to a callee, the stale caller
would still load from the cache, and the two versions would be mixed. This has been seen: after a
change to physics/effects/heightfield.py the force pass raised a ZeroDivisionError, and it ran
again once its cache was removed.

So the cache directory is named after a fingerprint of every source file of the package. Any
change to the source compiles everything anew, once (minutes on a small machine), and no two
versions are ever mixed:

    $NUMBA_CACHE_DIR/fufgym-<fingerprint>              if NUMBA_CACHE_DIR is set,
    $XDG_CACHE_HOME/fufgym/numba/<fingerprint>         otherwise (XDG_CACHE_HOME: ~/.cache).

The newest KEEP_VERSIONS directories are kept and older ones are deleted. Importing `physics`
sets this up before any kernel is decorated (numba picks a function's cache directory when it
decorates the function). numba.config.CACHE_DIR is process-wide, so other numba code that the
same process imports after `physics` caches there too.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

import numba

KEEP_VERSIONS = 3  # fingerprint directories kept beside the current one's

_PACKAGE = Path(__file__).resolve().parent


def source_fingerprint(package: Path = _PACKAGE) -> str:
    """16 hex digits of the SHA-256 of every .py file under `package` (paths and contents)."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def cache_directory(fingerprint: str) -> tuple[Path, str]:
    """(parent directory, name) of the cache of the source version `fingerprint` (module docstring)."""
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return Path(user), f"fufgym-{fingerprint}"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "fufgym" / "numba", fingerprint


def _prune(parent: Path, current: str, prefix: str) -> None:
    """Delete all but the newest KEEP_VERSIONS version directories beside `current`."""
    try:
        others = [p for p in parent.iterdir() if p.is_dir() and p.name != current and p.name.startswith(prefix)]
    except OSError:
        return
    others.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    for old in others[KEEP_VERSIONS:]:
        shutil.rmtree(old, ignore_errors=True)  # another process may be removing it too


def configure() -> Path:
    """Point numba's cache at this source version's directory (created if needed); returns it.
    Where that directory cannot be created (a read-only home), the same layout under the system's
    temporary directory is used instead."""
    fingerprint = source_fingerprint()
    parent, name = cache_directory(fingerprint)
    try:
        (parent / name).mkdir(parents=True, exist_ok=True)
    except OSError:
        parent, name = Path(tempfile.gettempdir()) / "fufgym-numba", fingerprint
        (parent / name).mkdir(parents=True, exist_ok=True)
    directory = parent / name
    os.utime(directory)  # the newest: pruning keeps the versions in use
    _prune(parent, name, "fufgym-" if name.startswith("fufgym-") else "")
    numba.config.CACHE_DIR = str(directory)
    return directory
