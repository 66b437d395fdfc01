"""The kernels' disk cache follows every source file they are built from, and keeps twins apart.

Numba keys a cached kernel on the file that defines it only, and the kernels inline helpers
from the package's other files (and the physics terms of ``swarmband.fields`` and
``swarmband.dynamics``): without the stamp of ``kernels._jit``, an edit to ``_core.py`` (or
a ``git pull`` that changes only it) would leave every cached kernel running the old code.
The serial and thread-pool kernels compiled from one function (``_jit.twins``) must each
load their own machine code from the cache.
"""

from __future__ import annotations

import importlib
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numba
import pytest

import swarmband
from swarmband.kernels import _jit

# One holonomic robot at rest pushed by u = (1, 0) for 0.5 s: x = 0.5 with the package's
# own integration.
PROBE = """
import numpy as np
from swarmband.kernels._dense import integrate_serial
from swarmband.kernels._pack import pack_vehicle
model, veh = pack_vehicle(None)
z = np.zeros(1)
o = [np.zeros(1) for _ in range(4)]
integrate_serial(z, z, z, z, np.ones(1), z, veh, model, 0.5, *o)
print(repr(float(o[0][0])), sum(integrate_serial.stats.cache_hits.values()))
"""


def _probe(root: Path, cache: Path) -> tuple[float, int]:
    """The probe's x, and whether its kernel came from the cache (1) or was compiled (0)."""
    env = dict(os.environ, PYTHONPATH=str(root), NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, timeout=600, check=True)
    x, hits = out.stdout.strip().splitlines()[-1].split()
    return float(x), int(hits)


def _copy_of_the_package(tmp_path: Path) -> Path:
    root = tmp_path / "src"
    shutil.copytree(Path(swarmband.__file__).parent, root / "swarmband",
                    ignore=shutil.ignore_patterns("__pycache__"))
    return root


def test_an_edited_helper_recompiles_the_cached_kernels_that_inline_it(tmp_path: Path) -> None:
    """A kernel of ``_dense.py``, cached, is compiled again after an edit to the holonomic
    step it inlines, written once in ``fields/vehicle.py`` and lifted (the file of the kernel
    itself unchanged), and runs the new code."""
    root = _copy_of_the_package(tmp_path)
    cache = tmp_path / "cache"
    assert _probe(root, cache) == (0.5, 0)
    assert _probe(root, cache) == (0.5, 1)
    term = root / "swarmband" / "fields" / "vehicle.py"
    text = term.read_text()
    old = "return px + dt * mx, py + dt * my, wrap(heading), speed"
    assert text.count(old) == 1
    term.write_text(text.replace(old, old.replace("px + dt * mx", "px + 2.0 * dt * mx")))
    assert _probe(root, cache) == (1.0, 0)


def test_an_edit_to_the_physics_packages_recompiles_the_cached_kernels(tmp_path: Path) -> None:
    """The kernels inline terms of ``swarmband.fields`` and ``swarmband.dynamics``: an edit
    to either (here a comment: the stamp does not read the code) recompiles them."""
    root = _copy_of_the_package(tmp_path)
    cache = tmp_path / "cache"
    assert _probe(root, cache) == (0.5, 0)
    for path in ("fields/avoid.py", "dynamics/holonomic.py"):
        assert _probe(root, cache) == (0.5, 1)
        with open(root / "swarmband" / path, "a") as f:
            f.write("\n# an edit\n")
        assert _probe(root, cache) == (0.5, 0), path


def test_every_cached_kernel_carries_the_package_stamp() -> None:
    """No kernel of the package is cached under Numba's per-file stamp alone (one made with a
    bare ``numba.njit(cache=True)`` would be)."""
    cached = []
    for name in ("_batched", "_bands", "_cells", "_cellsort", "_dense", "robot", "spacing"):
        module = importlib.import_module(f"swarmband.kernels.{name}")
        for value in vars(module).values():
            cache = getattr(value, "_cache", None)
            if isinstance(value, numba.core.registry.CPUDispatcher) and hasattr(
                    cache, "_cache_file"):
                cached.append(value)
    assert len(cached) > 20
    for d in cached:
        stamp = d._cache._cache_file._source_stamp
        assert isinstance(stamp, tuple) and stamp[-1] == _jit.SOURCES_STAMP, d


@pytest.mark.parametrize("path", ["kernels/_pack.py", "fields/avoid.py",
                                  "dynamics/unicycle.py", "fields/new/deeper.py"])
def test_the_stamp_changes_with_any_source_file(tmp_path: Path, path: str) -> None:
    copy = _copy_of_the_package(tmp_path) / "swarmband"
    before = _jit.sources_stamp(str(copy))
    assert before == _jit.SOURCES_STAMP
    os.utime(copy / "kernels" / "_core.py")  # touched, unchanged: the same stamp
    (copy / "cli" / "extra.py").write_text("# not a source of the kernels\n")
    assert _jit.sources_stamp(str(copy)) == before
    (copy / path).parent.mkdir(exist_ok=True)
    with open(copy / path, "a") as f:
        f.write("\n# an edit\n")
    assert _jit.sources_stamp(str(copy)) != before


# A module of twins that record which thread ran each iteration of their prange loop.
TWINS = """
import numba
from numba import prange
from swarmband.kernels._jit import twins


def threads(out):
    for i in prange(out.shape[0]):
        out[i] = numba.get_thread_id()


threads, threads_serial = twins(threads)
"""

RUN_TWINS = """
import numpy as np
import twinmod
for kernel in (twinmod.threads, twinmod.threads_serial):
    out = np.zeros(64, dtype=np.int64)
    kernel(out)
    print(len(set(out.tolist())), sum(kernel.stats.cache_hits.values()))
"""


def test_twins_each_load_their_own_code_from_the_cache(tmp_path: Path) -> None:
    """The thread-pool kernel of a twin runs its loop on both threads, the serial one on the
    calling thread only, compiled (first process) and loaded from the cache (second): under
    one name they would share a cache entry, and one of them would run the other's code."""
    (tmp_path / "twinmod.py").write_text(TWINS)
    src = Path(swarmband.__file__).parent.parent
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{src}",
               NUMBA_CACHE_DIR=str(tmp_path / "cache"), NUMBA_NUM_THREADS="2",
               NUMBA_THREADING_LAYER="workqueue")
    for hits in (0, 1):
        out = subprocess.run([sys.executable, "-c", RUN_TWINS], env=env, capture_output=True,
                             text=True, timeout=600, check=True)
        assert out.stdout.split() == ["2", str(hits), "1", str(hits)], out.stdout
    names = sorted(p.name.split("-")[0] for p in (tmp_path / "cache").rglob("*.nbi"))
    assert names == ["twinmod.threads", "twinmod.threads_serial"]


# Numba finds no writable cache place (as for a read-only install without a writable home,
# where its in-tree and user-wide locators both decline): only the locator of a set cache
# directory is left. Prints the cache directory the kernels took, then (with "run") the
# integration's result and how many of its kernels came from the cache.
NO_PLACE = """
import sys
import numba.core.caching as caching
caching.CacheImpl._locator_classes = [caching.UserProvidedCacheLocator]
import numba
import numpy as np
from swarmband.kernels._dense import integrate_serial
from swarmband.kernels._pack import pack_vehicle
print(numba.config.CACHE_DIR)
if sys.argv[1] == "run":
    model, veh = pack_vehicle(None)
    z = np.zeros(1)
    o = [np.zeros(1) for _ in range(4)]
    integrate_serial(z, z, z, z, np.ones(1), z, veh, model, 0.5, *o)
    print(repr(float(o[0][0])), sum(integrate_serial.stats.cache_hits.values()))
"""


def _no_place(tmp: Path, run: bool = True) -> tuple[str, float, int]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["TMPDIR"] = str(tmp)
    out = subprocess.run([sys.executable, "-c", NO_PLACE, "run" if run else "import"],
                         env=env, capture_output=True, text=True, timeout=600, check=True)
    lines = out.stdout.strip().splitlines()
    if not run:
        return lines[-1], math.nan, 0
    x, hits = lines[-1].split()
    return lines[-2], float(x), int(hits)


def test_without_a_writable_cache_place_the_kernels_cache_in_a_private_directory(
    tmp_path: Path,
) -> None:
    """Numba would refuse ``cache=True`` ("no locator available") and the import would fail;
    the kernels cache in the user's own directory under the temporary directory instead,
    and a second process loads them from it."""
    cache, x, hits = _no_place(tmp_path)
    assert cache == str(tmp_path / f"swarmband-numba-{os.getuid()}")
    assert (x, hits) == (0.5, 0)
    assert oct(os.stat(cache).st_mode & 0o777) == oct(0o700)
    assert _no_place(tmp_path) == (cache, 0.5, 1)  # the second process loads it


def test_a_cache_directory_others_can_write_is_not_used(tmp_path: Path) -> None:
    """Someone else's (or a world-writable) directory of that name could hold pickles they
    wrote: a new private directory is taken instead."""
    taken = tmp_path / f"swarmband-numba-{os.getuid()}"
    taken.mkdir()
    taken.chmod(0o777)
    cache = _no_place(tmp_path, run=False)[0]
    assert Path(cache).parent == tmp_path and Path(cache) != taken
    assert os.stat(cache).st_mode & 0o077 == 0
    assert list(taken.iterdir()) == []


def test_two_processes_saving_one_kernel_at_once_keep_each_entry(tmp_path: Path) -> None:
    """Numba numbers a new entry after the index it read: two writers that both read the
    index before either saved would both write entry 1, and the index would name one
    signature over the other's machine code ("can't unbox array" ever after). Under the
    package's lock the second reads the index only once the first has saved.

    The writers are threads with their own lock files open (flock excludes them as it does
    processes); each waits after reading the index for the other to read it too, which only
    an unlocked cache lets happen (the wait then gives up)."""
    import threading

    from numba.core.caching import IndexDataCacheFile

    cf = IndexDataCacheFile(str(tmp_path), "kernel", "stamp")
    _jit._one_writer(cf)
    both_read = threading.Barrier(2, timeout=0.5)
    read = cf._load_index

    def read_then_wait() -> dict[object, str]:
        index = read()
        try:
            both_read.wait()
        except threading.BrokenBarrierError:
            pass
        return index

    cf._load_index = read_then_wait  # type: ignore[method-assign]
    keys = {("float64",): "f64 code", ("float32",): "f32 code"}
    threads = [threading.Thread(target=cf.save, args=kv) for kv in keys.items()]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30.0)
    cf._load_index = read  # type: ignore[method-assign]
    index = read()
    assert set(index) == set(keys) and len(set(index.values())) == 2, index
    for key, code in keys.items():
        assert cf.load(key) == code
