"""The numba cache folder is keyed by the cueing sources; folders of older sources are cleaned, not piled up;
the plant's matrix exponentials are memoised in it (a warm run imports no scipy)."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import cueing


def _folders(base):
    return sorted(p.name for p in base.iterdir())


def test_old_unused_folders_go_recent_and_latest_stay(tmp_path):
    base = tmp_path / "numba"
    base.mkdir()
    now = time.time()
    ages_h = {"a_30min": 0.5, "b_2d": 48, "c_3d": 72, "d_10d": 240, "e_20d": 480, "f_30d": 720}
    for name, hours in ages_h.items():
        (base / name).mkdir()
        (base / name / "kernel.nbi").write_bytes(b"x")
        os.utime(base / name, (now - hours * 3600, now - hours * 3600))
    current = base / "current"
    current.mkdir()
    removed = cueing.remove_stale_caches(current, now)
    # kept: the current folder, the KEEP_CACHES - 1 most recently used others, and any used within KEEP_RECENT_S
    assert cueing.KEEP_CACHES == 3 and cueing.KEEP_RECENT_S == 3600
    assert _folders(base) == ["a_30min", "b_2d", "current"]
    assert sorted(p.name for p in removed) == ["c_3d", "d_10d", "e_20d", "f_30d"]
    assert cueing.remove_stale_caches(current, now) == []  # nothing left to do, no error


def test_two_processes_cleaning_at_once_both_succeed(tmp_path):
    base = tmp_path / "numba"
    base.mkdir()
    old = time.time() - 30 * 24 * 3600
    for k in range(40):
        (base / f"old{k:02d}").mkdir()
        for j in range(20):
            (base / f"old{k:02d}" / f"f{j}.nbc").write_bytes(b"y" * 1000)
        os.utime(base / f"old{k:02d}", (old - k, old - k))
    (base / "cur").mkdir()
    code = ("import sys, pathlib, cueing; "
            "cueing.remove_stale_caches(pathlib.Path(sys.argv[1]))")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(base / "cur")]) for _ in range(2)]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    assert _folders(base) == ["cur", "old00", "old01"]



def test_expm_is_scipys_result_then_read_back_from_the_cache(tmp_path, monkeypatch):
    import numpy as np
    import scipy.linalg

    from cueing.plant import build as B

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    rng = np.random.default_rng(7)
    x = rng.normal(size=(5, 5)) * 3.0
    want = scipy.linalg.expm(x)
    assert B.expm(x).tobytes() == want.tobytes()  # computed, then stored
    (entry,) = (tmp_path / "expm").iterdir()
    monkeypatch.setattr(scipy.linalg, "expm", lambda m: 1 / 0)  # a second call must not compute
    assert B.expm(x).tobytes() == want.tobytes()
    monkeypatch.undo()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    entry.write_bytes(b"damaged")  # a broken entry is recomputed and replaced
    assert B.expm(x).tobytes() == want.tobytes()
    assert np.load(entry).tobytes() == want.tobytes()
    B.expm(x.T)  # another matrix, another entry
    assert len([p for p in (tmp_path / "expm").iterdir() if p.suffix == ".npy"]) == 2
    assert not [p for p in (tmp_path / "expm").iterdir() if p.name.startswith(".")]  # no temporary left


def test_expm_without_a_writable_cache_just_computes(tmp_path, monkeypatch):
    import numpy as np
    import scipy.linalg

    from cueing.plant import build as B

    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocker))
    x = np.array([[0.0, 1.0], [-4.0, -0.4]])
    assert B.expm(x).tobytes() == scipy.linalg.expm(x).tobytes()


def test_the_subpackages_left_out_of_the_cache_key_hold_no_kernels():
    """cueing.HOST_ONLY is outside the digest: safe only while nothing there defines a numba kernel (calling
    one defined elsewhere is fine: its source is in the digest)."""
    import ast
    from pathlib import Path

    import cueing

    root = Path(cueing.__file__).parent
    for sub in cueing.HOST_ONLY:
        files = sorted((root / sub).rglob("*.py"))
        assert files, sub
        for path in files:
            for node in ast.walk(ast.parse(path.read_text())):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
                assert not any(n.split(".")[0] == "numba" for n in names), f"{path.relative_to(root)} imports numba"
