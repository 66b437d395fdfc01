"""What a run will need, estimated before it starts: memory at its peak, disk for its data.

A run that cannot fit is refused before any work (exit 2 on the command line, with what to
change), instead of failing after minutes of simulation, or being killed by the system (or
a container's memory limit) when the pages of an over-committed array are touched.

The peak is the sum of the parts that can be alive together, each sized from the run:

- the start: drawing the robots apart (``init``) lists every pair of robots within four
  vehicle radii with a k-d tree, twice alive in its second round: ``START_PER_PAIR`` bytes a
  pair at the start's density (a million robots in the 60 m square of ``paper-circle`` make
  6.2e8 such pairs: 27 GB, which is what the system killed);
- the robots: state, the engine's and the kernels' per-robot arrays, the metrics;
- the neighbour search: the compiled cell list costs nothing per neighbour, but the NumPy
  reference's k-d tree (``sim.kernel = "numpy"``) and the even mode list every sensing pair
  (``PAIR_BYTES`` a directed pair), at the density of the start or of the formation's band,
  whichever is denser; an ``[n, n]`` mask (``sim.search = "dense"`` on NumPy) and lossy or
  latent links (a table of what each robot heard of each other) ``TABLE_BYTES`` per entry;
- Numba, LLVM and the compiled kernels once loaded;
- the trajectory: the recorder's arrays and, while writing it, Parquet's columns;
- the figures, where drawn: the paths figure draws a line per robot.

The constants were measured as the peak resident set (``VmHWM`` of a child process, reset
just before the part measured) on the 2-core AMD EPYC (family 25 model 1, Zen 3) VM of
2026-12-22, NumPy 2 and SciPy 1.17; docs/performance.md has the table.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from swarmband.errors import InvalidInput

if TYPE_CHECKING:  # the engine checks a spec before it runs it
    from swarmband.sim.engine import RunSpec

#: Bytes of memory per recorded (step, robot): the recorder's arrays (x, y, heading, speed,
#: active: 33 B) and, at the peak while writing trajectory.parquet, the columns built for it
#: and the encoder's buffers (72 B more, measured for 2e6 rows).
MEMORY_PER_ROW = 110
#: Bytes on disk per recorded (step, robot) in trajectory.parquet (Snappy-compressed floats
#: barely shrink: 33 B measured for 2e6 rows; with a margin).
DISK_PER_ROW = 45
#: Memory of the run itself per robot (state, the engine's and kernels' arrays, the final
#: step's metrics): 234 B measured for 1e6 robots on the kernels, 283 B for 1e5 on NumPy.
MEMORY_PER_ROBOT = 320
#: Drawing the start apart, per pair of robots closer than four vehicle radii (the k-d
#: tree's pair list of one round alive beside the next round's: 38-44 B measured from 1e5
#: to 4e5 robots), and per robot (the tree, the positions: 47 B measured for 1e6).
START_PER_PAIR = 44
START_PER_ROBOT = 64
#: The NumPy neighbour search and the even mode, per directed sensing pair (the pair
#: indices both ways and the repulsion's per-pair terms: 93-129 B measured).
PAIR_BYTES = 130
#: An [n, n] mask (dense search) or per-receiver table (lossy or latent links), per entry
#: (the heard positions and times, the mask and the offsets: 122-149 B measured).
TABLE_BYTES = 160
#: Numba, LLVM and the compiled kernels, once loaded (103 MiB measured for the serial ones).
KERNELS_BYTES = 160 * 1024**2
#: The figures: Matplotlib and the fixed images (59 MB measured), per robot where a run has
#: two recorded steps or more (the paths figure's line: 12 KB), and per robot and time
#: sample drawn (72 B; at most FIGURE_SAMPLES samples).
FIGURES_BYTES = 64 * 1024**2
FIGURES_PER_ROBOT = 12 * 1024
FIGURES_PER_SAMPLE = 72
FIGURE_SAMPLES = 3000
#: Only this share of the available memory is planned for: the interpreter, the libraries
#: and the metrics need the rest.
MEMORY_SHARE = 0.8
#: Robots start at least this many vehicle radii apart (scenarios.builder).
START_GAP_RADII = 4.0

_GIB = 1024.0**3
_NO_LIMIT = 2**60  # cgroup v1 writes "no limit" as the largest page-aligned int64


def _gib(n: float) -> str:
    return f"{n / _GIB:.3g} GiB" if n >= 0.1 * _GIB else f"{n / 1024.0**2:.3g} MiB"


# -- the estimate ----------------------------------------------------------------------------


def pair_fraction(radius: float, side: float) -> float:
    """The probability that two points drawn uniformly in a square of ``side`` lie within
    ``radius`` of each other (the exact distance distribution in a square)."""
    if side <= 0.0:
        return 1.0
    s = radius / side
    if s >= math.sqrt(2.0):
        return 1.0
    if s <= 1.0:
        return math.pi * s * s - 8.0 / 3.0 * s**3 + 0.5 * s**4
    return (
        1.0 / 3.0 + (math.pi - 2.0) * s * s - 0.5 * s**4
        + 4.0 / 3.0 * (2.0 * s * s + 1.0) * math.sqrt(s * s - 1.0)
        - 4.0 * s * s * math.acos(1.0 / s)
    )  # fmt: skip


def expected_neighbours(n: int, half_width: float, radius: float) -> float:
    """The expected number of other robots within ``radius`` of a robot, for ``n`` robots
    uniform in a square of ``half_width`` (``init.spread``)."""
    return max(n - 1, 0) * pair_fraction(radius, 2.0 * half_width)


def start_memory(n: int, half_width: float, min_gap: float) -> int:
    """Bytes the start takes to draw ``n`` robots apart (see the module's docstring)."""
    if half_width == 0.0:  # everyone at the anchor: nothing is drawn apart
        return n * START_PER_ROBOT
    pairs = 0.5 * n * expected_neighbours(n, half_width, min_gap)
    return int(n * START_PER_ROBOT + pairs * START_PER_PAIR)


@dataclass(frozen=True)
class Needs:
    """A run's estimated needs, in bytes, and the parts of its peak memory."""

    rows: int  # recorded (step, robot) rows
    memory: int
    disk: int
    parts: dict[str, int] = field(default_factory=dict)
    neighbours: float = 0.0  # expected sensing neighbours per robot, where they cost memory


def _band_neighbours(spec: RunSpec, radius: float) -> float:
    """Expected neighbours within ``radius`` once the robots are in the formation's band
    (of width dR_in + dR_out along the perimeter; a disc wider than the band holds a
    strip of it)."""
    f = spec.plan.base
    width = max(f.dR_in + f.dR_out, 1e-9)
    area = f.perimeter * width
    inside = min(math.pi * radius * radius, 2.0 * radius * width)
    return max(spec.swarm.n - 1, 0) * min(1.0, inside / area)


def _start_neighbours(spec: RunSpec, radius: float) -> float:
    pos = spec.swarm.init_pos
    n = spec.swarm.n
    if n < 2:
        return 0.0
    side = float(max(pos[:, 0].max() - pos[:, 0].min(), pos[:, 1].max() - pos[:, 1].min()))
    return (n - 1) * pair_fraction(radius, side)


def estimate(spec: RunSpec, figures: bool = False) -> Needs:
    """The memory a run needs at its peak, and the disk its trajectory takes.

    Args:
        spec: the run.
        figures: the run's figures are drawn too (``swarmband run`` without
            ``--no-figures``).
    """
    n = spec.swarm.n
    rows = spec.recorded_steps * n
    from swarmband.sim.engine import KERNEL_MIN  # loaded: the spec is the engine's

    compiled = spec.kernel == "numba" or (spec.kernel == "auto" and n >= KERNEL_MIN)
    parts = {
        "trajectory": rows * MEMORY_PER_ROW,
        "robots": n * MEMORY_PER_ROBOT,
        "kernels": KERNELS_BYTES if compiled else 0,
    }
    pos = spec.swarm.init_pos
    half = 0.5 * float((pos.max(axis=0) - pos.min(axis=0)).max()) if n else 0.0
    gap = START_GAP_RADII * float(spec.swarm.vehicle_radius.min()) if n else 0.0
    start = start_memory(n, half, gap)
    radius = spec.swarm.sensing_radius
    search = 0
    k = 0.0
    if not compiled and (spec.search == "dense" or (spec.search == "auto" and n <= 400)):
        search += n * n * TABLE_BYTES  # the [n, n] mask
    elif not compiled:  # the k-d tree's pair list
        k = max(_start_neighbours(spec, radius), _band_neighbours(spec, radius))
        search += int(n * k * PAIR_BYTES)
    even = spec.plan.even
    if even is not None:  # the spacing neighbours, listed by a k-d tree on every backend
        reach = max(radius, (even.neighbours + 1) * spec.plan.base.perimeter / max(n, 1))
        ke = max(_start_neighbours(spec, reach), _band_neighbours(spec, reach))
        k = max(k, ke)
        search += int(n * ke * PAIR_BYTES)
    if not spec.comms.perfect_links:  # what each robot heard of each other
        search += n * n * TABLE_BYTES
    parts["neighbours"] = search
    if figures and spec.recorded_steps >= 1:
        per = 0
        if spec.recorded_steps >= 2:
            per = FIGURES_PER_ROBOT + FIGURES_PER_SAMPLE * min(spec.recorded_steps, FIGURE_SAMPLES)
        parts["figures"] = FIGURES_BYTES + n * per
    memory = max(start, sum(parts.values()))  # the start's pair list is gone once it runs
    parts["start"] = start
    return Needs(rows=rows, memory=memory, disk=rows * DISK_PER_ROW, parts=parts, neighbours=k)


# -- what is available -----------------------------------------------------------------------


@dataclass(frozen=True)
class Limit:
    """The memory a new allocation may take, and which limit that is."""

    available: int
    source: str  # "MemAvailable", "cgroup v2 memory.max of /a/b", ...


def _read_int(path: Path) -> int | None:
    """The integer in a cgroup file; None where it is missing, unreadable or ``max``."""
    try:
        text = path.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        return None
    if text == "max":
        return None
    try:
        value = int(text)
    except ValueError:
        return None
    return None if value >= _NO_LIMIT else value


def _inactive_file(path: Path, key: str) -> int:
    """Page cache the kernel reclaims before it kills (``memory.stat``'s ``key``), 0 if
    unknown: the room is the limit less the working set, as container tools count it."""
    try:
        for line in path.read_text(encoding="ascii").splitlines():
            name, _, value = line.partition(" ")
            if name == key:
                return int(value)
    except (OSError, UnicodeDecodeError, ValueError):
        pass
    return 0


def cgroup_room(directory: Path, top: Path, version: int) -> tuple[int, str] | None:
    """The least room under a memory limit from ``directory`` up to ``top`` (a limit of a
    parent cgroup holds for its children too), with the cgroup that has it.

    v2: ``memory.max`` less ``memory.current`` (and its reclaimable ``inactive_file``); v1:
    ``memory.limit_in_bytes`` less ``memory.usage_in_bytes`` (less ``total_inactive_file``).
    Files that are missing or unreadable, and "max", are no limit.
    """
    limit_f, usage_f, stat_key = (
        ("memory.max", "memory.current", "inactive_file")
        if version == 2
        else ("memory.limit_in_bytes", "memory.usage_in_bytes", "total_inactive_file")
    )
    best: tuple[int, str] | None = None
    d = directory
    while True:
        limit = _read_int(d / limit_f)
        if limit is not None:
            used = _read_int(d / usage_f) or 0
            used = max(0, used - _inactive_file(d / "memory.stat", stat_key))
            room = max(0, limit - used)
            if best is None or room < best[0]:
                rel = d.relative_to(top).as_posix()
                best = (room, f"cgroup v{version} {limit_f} {_gib(limit)} of /{rel.strip('.')}")
        if d == top or d.parent == d:
            return best
        d = d.parent


def _own_cgroups(proc: Path, root: Path) -> list[tuple[Path, Path, int]]:
    """``(directory, mount point, version)`` of this process's memory cgroups, from
    ``/proc/self/cgroup`` and ``/proc/self/mountinfo`` (``root``: where ``/`` is)."""
    try:
        lines = (proc / "cgroup").read_text(encoding="ascii").splitlines()
        mounts = (proc / "mountinfo").read_text(encoding="ascii").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    paths: dict[int, str] = {}
    for line in lines:
        hid, ctrls, path = [*line.split(":", 2), "", ""][:3]
        if hid == "0" and ctrls == "":
            paths[2] = path
        elif "memory" in ctrls.split(","):
            paths[1] = path
    found = []
    for m in mounts:
        pre, _, post = m.partition(" - ")
        f, p = pre.split(), post.split()
        if len(f) < 5 or len(p) < 3:
            continue
        memory_v1 = p[0] == "cgroup" and "memory" in p[2].split(",")
        version = 2 if p[0] == "cgroup2" else 1 if memory_v1 else 0
        if version not in paths:
            continue
        mroot, point, own = f[3], root / f[4].lstrip("/"), paths.pop(version)
        # the cgroup's path below the mount's root; a cgroup namespace shows "/" for both
        rel = os.path.relpath(own, mroot) if own.startswith(mroot) else "."
        found.append((point / rel, point, version))
    return found


def _mem_available(proc: Path) -> int | None:
    try:
        with open(proc.parent / "meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def memory_limit(proc: Path = Path("/proc/self"), root: Path = Path("/")) -> Limit | None:
    """The memory a new allocation may take: the least of Linux's ``MemAvailable`` and the
    room under this process's cgroup limits (v2 and v1, its own and its parents'); the
    physical memory where none of these can be read; None where nothing can."""
    found: list[tuple[int, str]] = []
    avail = _mem_available(proc)
    if avail is not None:
        found.append((avail, "MemAvailable"))
    for directory, top, version in _own_cgroups(proc, root):
        got = cgroup_room(directory, top, version)
        if got is not None:
            found.append(got)
    if found:
        return Limit(*min(found))
    try:
        return Limit(int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE")),
                     "physical memory")  # fmt: skip
    except (AttributeError, ValueError, OSError):
        return None


# -- the checks ------------------------------------------------------------------------------


def _limit(available: int | Limit | None) -> Limit | None:
    if isinstance(available, int):
        return Limit(available, "given")
    return memory_limit() if available is None else available


def _advice(spec: RunSpec, need: Needs) -> str:
    """What to change for each part of a tenth of the peak or more, the largest first."""
    tips = {
        "trajectory": f"raise sim.record_every (now {spec.record_every}; 0 keeps only the "
        "final step) or shorten sim.duration",
        "neighbours": f"lower swarm.sensing_radius (about {need.neighbours:,.0f} neighbours "
        "per robot) or raise init.spread"
        + ("" if spec.kernel != "numpy" else " or take sim.kernel = 'auto'")
        + ("" if spec.comms.perfect_links else "; lossy or latent links keep an n x n table "
           "of what each robot heard: comms.loss, latency and period 0 keep none"),
        "start": "raise init.spread (robots start four vehicle radii apart)",
        "figures": "draw no figures (--no-figures)",
        "kernels": "take sim.kernel = 'numpy' (a small swarm)",
    }  # fmt: skip
    big = sorted((p for p in tips if need.parts.get(p, 0) >= 0.1 * need.memory),
                 key=lambda p: -need.parts[p])  # fmt: skip
    return "; ".join([tips[p] for p in big] + ["or use fewer robots (swarm.n_robots)"])


def _parts(need: Needs) -> str:
    big = sorted(((v, k) for k, v in need.parts.items() if v >= 0.05 * need.memory), reverse=True)
    return ", ".join(f"{k} {_gib(v)}" for v, k in big)


def check_memory(spec: RunSpec, available: int | Limit | None = None,
                 figures: bool = False) -> None:
    """Refuse a run whose peak memory would not fit.

    Args:
        spec: the run.
        available: bytes (or a :class:`Limit`) available; None: :func:`memory_limit`.
        figures: its figures are drawn too.

    Raises:
        InvalidInput: naming what it would take, what there is (and which limit), and what
            to change.
    """
    got = _limit(available)
    if got is None:
        return
    need = estimate(spec, figures=figures)
    if need.memory > MEMORY_SHARE * got.available:
        raise InvalidInput(
            f"the run would need about {_gib(need.memory)} of memory at its peak "
            f"({_parts(need)}; {spec.swarm.n:,} robots, {spec.recorded_steps:,} recorded "
            f"steps), {_gib(got.available)} is available ({got.source}): " + _advice(spec, need)
        )


def check_start(n: int, spread: float, vehicle_radius: float,
                available: int | Limit | None = None) -> None:
    """Refuse a start whose drawing alone would not fit in memory: ``n`` robots drawn in the
    square of half-width ``spread``, at least four ``vehicle_radius`` apart.

    Raises:
        InvalidInput: naming the start's density, what it would take, what there is, and the
            spread that would fit.
    """
    got = _limit(available)
    if got is None:
        return
    gap = START_GAP_RADII * vehicle_radius
    need = start_memory(n, spread, gap)
    room = MEMORY_SHARE * got.available
    if need <= room:
        return
    lo, hi = spread, max(spread, gap, 1.0)
    while start_memory(n, hi, gap) > room and hi < 1e9:
        lo, hi = hi, 2.0 * hi
    for _ in range(40):  # the smallest spread that fits, to 3 significant figures
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if start_memory(n, mid, gap) <= room else (mid, hi)
    # and sparse enough that the rejection finds room: about one other within the gap
    hi = max(hi, gap * math.sqrt(math.pi * n) / 2.0)
    k = expected_neighbours(n, spread, gap)
    raise InvalidInput(
        f"a spread of {spread:g} m starts {n:,} robots with about {k:,.0f} others within "
        f"{gap:g} m (four vehicle radii) of each: drawing them apart would need about "
        f"{_gib(need)} of memory, {_gib(got.available)} is available ({got.source}): raise "
        f"init.spread to at least {float(f'{hi:.3g}'):g} m or use fewer robots (swarm.n_robots)"
    )


def check_disk(spec: RunSpec, folder: Path, free: int | None = None) -> None:
    """Refuse a run whose trajectory would not fit on the disk that holds ``folder``.

    Raises:
        ValueError: naming what it would take, what is free, and what to change.
    """
    if free is None:
        try:
            free = shutil.disk_usage(folder).free
        except OSError:
            return
    need = estimate(spec)
    if need.disk > free:
        raise InvalidInput(
            f"trajectory.parquet would take about {_gib(need.disk)} on disk, {_gib(free)} is "
            f"free in {folder}: raise sim.record_every (now {spec.record_every}; 0 keeps only "
            "the final step), shorten sim.duration or use fewer robots"
        )
