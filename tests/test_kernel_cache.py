"""The kernel cache is cleared exactly when the package's sources change (bilateral_env/kernel_cache.py)."""

from __future__ import annotations

from bilateral_env.kernel_cache import STAMP, clear_stale_kernels, source_hash


def test_cached_kernels_go_when_any_source_changes_and_stay_otherwise(tmp_path):
    package = tmp_path / "pkg"
    (package / "sub" / "__pycache__").mkdir(parents=True)
    (package / "__pycache__").mkdir()
    (package / "kernel.py").write_text("def f(): return 1\n")
    (package / "sub" / "callee.py").write_text("def g(): return 2\n")
    kernels = [package / "__pycache__" / "kernel.f-1.py311.nbi",
               package / "sub" / "__pycache__" / "callee.g-1.py311.nbc"]
    other = package / "__pycache__" / "kernel.cpython-311.pyc"

    def cache():
        for path in (*kernels, other):
            path.write_bytes(b"x")

    cache()
    assert clear_stale_kernels(package)          # no stamp yet: cleared, stamped
    assert not any(p.exists() for p in kernels) and other.exists()
    assert (package / "__pycache__" / STAMP).read_text() == source_hash(package)
    cache()
    assert not clear_stale_kernels(package) and all(p.exists() for p in kernels)   # nothing changed
    (package / "sub" / "callee.py").write_text("def g(): return 3\n")   # a callee in another module
    assert clear_stale_kernels(package) and not any(p.exists() for p in kernels)
    (package / "new.py").write_text("")
    cache()
    assert clear_stale_kernels(package)          # a new module counts too
