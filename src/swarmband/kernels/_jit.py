"""How the kernels are compiled: typed decorators, serial and thread-pool twins, the disk cache.

Every kernel is compiled with ``cache=True`` (the compiled code lands in ``__pycache__``, so a
process pays the compile time once per machine), ``error_model="numpy"`` (a division by zero
gives inf instead of raising, which keeps loops vectorisable) and the fast-math flags
``contract`` (fused multiply-adds), ``reassoc`` and ``nsz`` (which let LLVM vectorise sums
over neighbours; the order of a sum changes its last bits, nothing more).

A kernel with ``prange`` loops is written once and compiled twice by :func:`twins`: on
Numba's thread pool, and on the calling thread (small problems, where a pool launch costs
more than the work).

Numba keys a kernel's disk cache on the source of the file that defines it, not on the
helpers it inlines from other files: edit ``_fastmath.fexp`` (or a physics term of
``swarmband.fields`` or ``swarmband.dynamics``) and every cached kernel elsewhere would go on
running the old code (after a ``git pull`` of an editable install, too). The decorators
below therefore add a hash of every source file of the packages the kernels are built from
to each kernel's cache key (:data:`SOURCES_STAMP`).
"""

from __future__ import annotations

import hashlib
import os
import types
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

try:
    import fcntl
except ImportError:  # not POSIX: Numba's own, unlocked cache
    fcntl = None  # type: ignore[assignment]

F = TypeVar("F", bound=Callable[..., Any])

FASTMATH = {"contract", "reassoc", "nsz"}

STAMPED = ("kernels", "fields", "dynamics")
"""The subpackages of ``swarmband`` whose sources :data:`SOURCES_STAMP` covers: the kernels,
and the physics terms they inline."""


def sources_stamp(root: str, packages: tuple[str, ...] = STAMPED) -> str:
    """SHA-256 of the names and contents of the ``.py`` files in ``root``'s ``packages``
    (subpackages included)."""
    h = hashlib.sha256()
    for package in packages:
        top = os.path.join(root, package)
        for here, dirs, files in os.walk(top):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            for name in sorted(files):
                if name.endswith(".py"):
                    path = os.path.join(here, name)
                    with open(path, "rb") as f:
                        rel = os.path.relpath(path, root).replace(os.sep, "/")
                        h.update(rel.encode() + b"\0" + f.read() + b"\0")
    return h.hexdigest()


SOURCES_STAMP = sources_stamp(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
"""The hash of the kernels' sources (:data:`STAMPED`) that every kernel's cache entry is
keyed on."""


def _keyed_on_the_package(dispatcher: Any) -> Any:
    """Key a cached dispatcher's disk cache on :data:`SOURCES_STAMP` as well as on its own
    file (Numba's stamp), so that an edit to any source the kernels are built from (any
    file of :data:`STAMPED`) recompiles every kernel.

    This reaches into Numba's cache object (``_cache._cache_file._source_stamp``, Numba
    0.59-0.68); where that is not there, Numba's own stamp is left, as without this.
    """
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    if cache_file is not None and hasattr(cache_file, "_source_stamp"):
        cache_file._source_stamp = (cache_file._source_stamp, SOURCES_STAMP)
        _one_writer(cache_file)
    return dispatcher


def _one_writer(cache_file: Any) -> None:
    """Make Numba's save and load of one kernel's cache entries atomic across processes: an
    exclusive lock on ``<index>.lock`` while an entry is saved, a shared one while one is
    loaded.

    Numba numbers a new entry's data file after the index it has just read, so two
    processes that compile two signatures of one kernel at once (the two workers of
    :mod:`swarmband.sim.warm`, float64 and float32) can both write entry 1: the index then
    names one signature and the file holds the other's machine code, and every later call
    fails with "can't unbox array". Where no lock can be taken (no ``fcntl``, a cache
    directory not made yet), Numba's own behaviour is left.
    """
    index = getattr(cache_file, "_index_path", None)
    if fcntl is None or index is None:
        return
    path = index + ".lock"

    def locked(op: Callable[..., Any], mode: int) -> Callable[..., Any]:
        def run(*args: Any, **kwargs: Any) -> Any:
            try:
                f = open(path, "ab")
            except OSError:
                return op(*args, **kwargs)
            with f:
                fcntl.flock(f, mode)
                try:
                    return op(*args, **kwargs)
                finally:
                    fcntl.flock(f, fcntl.LOCK_UN)

        return run

    cache_file.save = locked(cache_file.save, fcntl.LOCK_EX)
    cache_file.load = locked(cache_file.load, fcntl.LOCK_SH)


def _private_cache_dir() -> str:
    """A cache directory for Numba that only this user can write: ``swarmband-numba-<uid>``
    in the system's temporary directory, kept between processes, or a new one where that
    name is taken by a directory another user could have written (Numba's cache files are
    pickles: loading one that someone else wrote would run their code)."""
    import stat
    import tempfile

    uid = os.getuid() if hasattr(os, "getuid") else None
    path = os.path.join(tempfile.gettempdir(), f"swarmband-numba-{uid or 0}")
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        pass
    except OSError:
        return tempfile.mkdtemp(prefix="swarmband-numba-")
    st = os.lstat(path)
    mine = stat.S_ISDIR(st.st_mode) and uid in (None, st.st_uid)
    if not mine or st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return tempfile.mkdtemp(prefix="swarmband-numba-")
    return path


def _cached_njit(fn: Callable[..., Any], **options: Any) -> Any:
    """``numba.njit(cache=True, **options)(fn)``, keyed on the package's sources.

    Where Numba finds no writable place for its cache (a read-only install and no writable
    home directory: a container run as an unprivileged user) it refuses ``cache=True`` with
    "cannot cache function ...: no locator available", and the import would fail; the
    cache then goes to :func:`_private_cache_dir` (for this process and the kernels defined
    after it). A ``NUMBA_CACHE_DIR`` the user set is left alone.
    """
    config: Any = numba.config
    try:
        d = numba.njit(cache=True, **options)(fn)
    except RuntimeError as e:
        if "no locator available" not in str(e) or config.CACHE_DIR:
            raise
        config.CACHE_DIR = _private_cache_dir()
        d = numba.njit(cache=True, **options)(fn)
    return _keyed_on_the_package(d)


def kernel(fn: F) -> F:
    """A cached, serial, nopython kernel (typed for mypy as the function itself)."""
    return cast(F, _cached_njit(fn, error_model="numpy", fastmath=FASTMATH))


def parallel_kernel(fn: F) -> F:
    """A cached kernel whose ``prange`` loops run on Numba's thread pool."""
    return cast(F, _cached_njit(fn, parallel=True, error_model="numpy", fastmath=FASTMATH))


def block(fn: F) -> F:
    """A cached serial function that the step kernels call, thread-pool and serial alike (not
    inlined: Numba's parallel passes over a large inlined body take minutes to compile).

    Inside one, an index computed from an argument (``x[blk * BLOCK + t]``) is not known to be
    >= 0, so Numba's negative-index select stays and LLVM gathers where it would load a
    vector: index the block's own elements through a view (``x[s0:s0 + m][t]``) or with an
    unsigned integer (``np.uint64``)."""
    return cast(F, _cached_njit(fn, error_model="numpy", fastmath=FASTMATH))


def inline(fn: F) -> F:
    """A helper inlined into the kernels that call it (Numba IR inlining)."""
    return cast(F, numba.njit(inline="always", error_model="numpy", fastmath=FASTMATH)(fn))


def twins(fn: F) -> tuple[F, F]:
    """``(parallel, serial)``: one function with ``prange`` loops compiled as a kernel on
    Numba's thread pool (:func:`parallel_kernel`) and as one on the calling thread
    (:func:`kernel`: without ``parallel`` Numba runs ``prange`` as ``range``).

    The serial kernel is compiled from a copy of the function named ``<name>_serial``: Numba
    files a cached kernel under its qualified name and first line, and keys the entries in
    that file on the signature and the bytecode, not on the compile options, so two kernels
    of the one function would load each other's machine code from the cache.
    """
    serial = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + "_serial",
                                fn.__defaults__, fn.__closure__)
    serial.__qualname__ = fn.__qualname__ + "_serial"
    serial.__module__ = fn.__module__
    serial.__doc__ = fn.__doc__
    serial.__annotations__ = fn.__annotations__
    return parallel_kernel(fn), kernel(cast(F, serial))
