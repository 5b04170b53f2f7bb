"""The numba cache directory per version of the physics' source (physics.kernel_cache)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numba

import physics
from physics import kernel_cache

PACKAGE = Path(physics.__file__).resolve().parent


def test_the_fingerprint_follows_every_source_file(tmp_path):
    """A copy of the package has the package's fingerprint; a change to one kernel file, or a new
    file, gives another (so a cached caller is never loaded beside a changed callee)."""
    copy = tmp_path / "physics"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    original = kernel_cache.source_fingerprint(copy)
    assert original == kernel_cache.source_fingerprint(PACKAGE)
    target = copy / "effects" / "heightfield.py"
    target.write_text(target.read_text() + "\n# a change\n")
    changed = kernel_cache.source_fingerprint(copy)
    (copy / "effects" / "extra.py").write_text("")
    assert len({original, changed, kernel_cache.source_fingerprint(copy)}) == 3


def test_the_directory_honours_numba_cache_dir_and_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    assert kernel_cache.cache_directory("abc") == (tmp_path / "numba", "fufgym-abc")
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert kernel_cache.cache_directory("abc") == (tmp_path / "xdg" / "fufgym" / "numba", "abc")


def test_configure_points_numba_there_and_keeps_the_newest_versions(monkeypatch, tmp_path):
    """Five older version directories (and a foreign one) beside the current: the newest
    KEEP_VERSIONS of ours stay, the foreign one is not touched; numba's CACHE_DIR is the current."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)  # restored after the test
    for k in range(5):
        old = tmp_path / f"fufgym-old{k}"
        old.mkdir()
        os.utime(old, (1000.0 + k, 1000.0 + k))
    (tmp_path / "someone-else").mkdir()
    current = kernel_cache.configure()
    assert current == tmp_path / f"fufgym-{kernel_cache.source_fingerprint()}" and current.is_dir()
    assert numba.config.CACHE_DIR == str(current)
    kept = sorted(p.name for p in tmp_path.iterdir())
    assert kept == sorted([current.name, "fufgym-old2", "fufgym-old3", "fufgym-old4", "someone-else"])


def test_importing_physics_caches_its_kernels_under_the_current_version():
    from physics.elements import kernels

    path = Path(kernels.plate_internal_forces._cache._cache_path)
    assert kernel_cache.source_fingerprint() in str(path)


def test_an_unwritable_cache_directory_falls_back_to_the_temporary_one(monkeypatch, tmp_path):
    """NUMBA_CACHE_DIR under a plain file (mkdir fails): the cache goes to the temporary
    directory's fufgym-numba/<fingerprint> instead of failing the import."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocker / "numba"))
    monkeypatch.setattr(kernel_cache.tempfile, "gettempdir", lambda: str(tmp_path / "tmp"))
    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)
    current = kernel_cache.configure()
    assert current == tmp_path / "tmp" / "fufgym-numba" / kernel_cache.source_fingerprint() and current.is_dir()
