"""numba_cache.refresh drops the package's cached kernels exactly when its sources change."""
from granbrown import numba_cache


def test_cached_kernels_are_dropped_when_any_source_changes(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    (tmp_path / "engines").mkdir()
    (tmp_path / "engines" / "cells.py").write_text("x = 1\n")
    (tmp_path / "engines" / "kernel.py").write_text("y = 2\n")
    cached = tmp_path / "engines" / "__pycache__" / "kernel.run-1.py311.nbi"

    def compiled():
        cached.parent.mkdir(exist_ok=True)
        cached.write_text("machine code")

    compiled()
    assert numba_cache.refresh(tmp_path) == 1                  # no stamp yet: nothing is trusted
    compiled()
    assert numba_cache.refresh(tmp_path) == 0 and cached.exists()
    (tmp_path / "engines" / "cells.py").write_text("x = 3\n")  # another module than the kernel's
    assert numba_cache.refresh(tmp_path) == 1 and not cached.exists()
