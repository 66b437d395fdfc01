"""The memory check before a run: the limit it reads (MemAvailable, cgroup v1 and v2), the
peak it estimates (start, neighbour search, trajectory, figures), and the refusal."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import swarmband as sb
import swarmband.scenarios as S
import swarmband.scenarios.builder as builder
import swarmband.sim.resources as R
from swarmband.cli import app
from swarmband.errors import InvalidInput
from swarmband.sim import Engine
from swarmband.workflow import prepare

GIB = 1024**3
MIB = 1024**2
MILLION = str(Path(__file__).resolve().parents[1] / "examples" / "million.toml")
runner = CliRunner()


def one_line(stderr: str) -> str:
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert lines[0].startswith("swarmband: error: "), lines[0]
    return lines[0]


@pytest.fixture
def limit_4gib(monkeypatch: pytest.MonkeyPatch) -> None:
    """A 4 GiB container, whatever this machine has."""
    monkeypatch.setattr(R, "memory_limit", lambda: R.Limit(4 * GIB, "test container"))


@pytest.fixture
def no_start(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail if the start is drawn: a refused start must be refused before (it took 27 GB)."""

    def refuse(*a: object, **k: object) -> None:
        raise AssertionError("the start was drawn")

    monkeypatch.setattr(builder, "_spread_out", refuse)


# -- the limit: MemAvailable and the cgroups -----------------------------------------------------


def fake_system(tmp: Path, cgroup: str, mounts: list[str], avail_kib: int | None = 8 * MIB) -> Path:
    """``tmp/proc/self`` with ``cgroup`` and ``mountinfo``, ``tmp/proc/meminfo``."""
    proc = tmp / "proc" / "self"
    proc.mkdir(parents=True)
    (proc / "cgroup").write_text(cgroup)
    (proc / "mountinfo").write_text("".join(m + "\n" for m in mounts))
    if avail_kib is not None:
        (tmp / "proc" / "meminfo").write_text(
            f"MemTotal:       {2 * avail_kib} kB\nMemAvailable:   {avail_kib} kB\n"
        )
    return proc


def put(d: Path, **files: str) -> None:
    d.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (d / name.replace("_", ".", 1)).write_text(text + "\n")


V2_MOUNT = "30 24 0:26 / /sys/fs/cgroup rw,nosuid,nodev - cgroup2 cgroup2 rw"
V1_MOUNT = "36 25 0:31 / /sys/fs/cgroup/memory rw,nosuid - cgroup cgroup rw,memory"


def test_cgroup_v2_limit_less_its_working_set(tmp_path: Path) -> None:
    proc = fake_system(tmp_path, "0::/jobs/a\n", [V2_MOUNT])
    put(tmp_path / "sys/fs/cgroup/jobs/a", memory_max=str(4 * GIB),
        memory_current=str(1 * GIB), memory_stat=f"anon 1\ninactive_file {256 * MIB}")  # fmt: skip
    got = R.memory_limit(proc, tmp_path)
    assert got is not None
    assert got.available == 4 * GIB - (1 * GIB - 256 * MIB)
    assert "memory.max" in got.source and "/jobs/a" in got.source


def test_cgroup_v2_max_is_no_limit_and_a_parent_limit_holds(tmp_path: Path) -> None:
    proc = fake_system(tmp_path, "0::/jobs/a\n", [V2_MOUNT])
    put(tmp_path / "sys/fs/cgroup/jobs/a", memory_max="max", memory_current=str(GIB))
    assert R.memory_limit(proc, tmp_path) == R.Limit(8 * GIB, "MemAvailable")
    put(tmp_path / "sys/fs/cgroup/jobs", memory_max=str(3 * GIB), memory_current=str(2 * GIB))
    got = R.memory_limit(proc, tmp_path)
    assert got is not None and got.available == GIB and "/jobs" in got.source


def test_cgroup_v1_limit_and_its_no_limit_value(tmp_path: Path) -> None:
    """v1 writes "no limit" as the largest page-aligned int64; a container's mount shows its
    own cgroup at the mount point (the mount's root is the cgroup's path)."""
    proc = fake_system(
        tmp_path, "12:pids:/docker/x\n4:memory:/docker/x\n0::/\n",
        ["36 25 0:31 /docker/x /sys/fs/cgroup/memory rw - cgroup cgroup rw,memory"],
    )  # fmt: skip
    mem = tmp_path / "sys/fs/cgroup/memory"
    put(mem, memory_limit_in_bytes="9223372036854771712", memory_usage_in_bytes=str(GIB))
    assert R.memory_limit(proc, tmp_path) == R.Limit(8 * GIB, "MemAvailable")
    put(mem, memory_limit_in_bytes=str(4 * GIB), memory_usage_in_bytes=str(GIB),
        memory_stat=f"cache 5\ntotal_inactive_file {512 * MIB}")  # fmt: skip
    got = R.memory_limit(proc, tmp_path)
    assert got is not None and got.available == 3 * GIB + 512 * MIB
    assert "v1 memory.limit_in_bytes 4 GiB" in got.source


def test_cgroup_v1_below_a_host_mount(tmp_path: Path) -> None:
    proc = fake_system(tmp_path, "4:memory:/batch/job7\n", [V1_MOUNT, V2_MOUNT])
    put(tmp_path / "sys/fs/cgroup/memory/batch/job7", memory_limit_in_bytes=str(2 * GIB),
        memory_usage_in_bytes=str(GIB // 2))  # fmt: skip
    got = R.memory_limit(proc, tmp_path)
    assert got is not None and got.available == GIB + GIB // 2 and "/batch/job7" in got.source


def test_the_least_limit_wins_and_unreadable_files_are_ignored(tmp_path: Path) -> None:
    proc = fake_system(tmp_path, "0::/a\n", [V2_MOUNT], avail_kib=GIB // 1024)
    put(tmp_path / "sys/fs/cgroup/a", memory_max=str(4 * GIB), memory_current="garbage")
    assert R.memory_limit(proc, tmp_path) == R.Limit(GIB, "MemAvailable")
    (proc / "mountinfo").unlink()  # nothing but meminfo left
    assert R.memory_limit(proc, tmp_path) == R.Limit(GIB, "MemAvailable")
    (tmp_path / "proc" / "meminfo").unlink()  # nothing readable: the physical memory
    got = R.memory_limit(proc, tmp_path)
    assert got is not None and got.source == "physical memory" and got.available > 0


# -- the estimate ---------------------------------------------------------------------------------


def test_the_neighbour_count_is_the_square_distance_distribution() -> None:
    rng = np.random.default_rng(0)
    a, b = rng.uniform(0, 60, (2, 400_000, 2))
    d = np.hypot(*(a - b).T)
    for r in (1.2, 30.0, 70.0):
        assert R.pair_fraction(r, 60.0) == pytest.approx(np.mean(d <= r), abs=3e-3)
    assert R.expected_neighbours(1_000_000, 30.0, 1.2) == pytest.approx(1235, rel=1e-3)


def numpy_spec(spread: float, n: int = 1000, **more: str) -> object:
    items = [f"swarm.n_robots={n}", "sim.kernel=numpy", "formation.R_star=500",
             f"init.spread={spread}", "sim.record_every=0",
             *(f"{k}={v}" for k, v in more.items())]  # fmt: skip
    with warnings.catch_warnings():  # a dense start may leave a pair closer than 0.6 m
        warnings.simplefilter("ignore", builder.StartOverlapWarning)
        return S.build(S.load("paper-circle", items).scenario)


def test_the_estimate_grows_with_the_density_at_the_start() -> None:
    """The NumPy reference lists every sensing pair: 10x the spread, about 1/60 the pairs."""
    dense = R.estimate(numpy_spec(30.0))  # type: ignore[arg-type]
    sparse = R.estimate(numpy_spec(300.0))  # type: ignore[arg-type]
    assert dense.neighbours == pytest.approx(999 * R.pair_fraction(30.0, 60.0), rel=0.05)
    assert dense.parts["neighbours"] > 20 * sparse.parts["neighbours"] > 0
    assert dense.memory > 10 * sparse.memory
    # drawing the start apart: the pairs within four vehicle radii
    assert R.start_memory(10**6, 30.0, 1.2) > 20 * GIB > 100 * R.start_memory(10**6, 2900.0, 1.2)


def test_lossy_links_cost_a_table_per_pair_of_robots() -> None:
    perfect = R.estimate(numpy_spec(3000.0, n=2000))  # type: ignore[arg-type]
    lossy = R.estimate(
        numpy_spec(3000.0, n=2000, **{"comms.loss": "0.1"})  # type: ignore[arg-type]
    )
    assert lossy.parts["neighbours"] - perfect.parts["neighbours"] == 2000**2 * R.TABLE_BYTES


def test_the_engine_refuses_before_its_tables(monkeypatch: pytest.MonkeyPatch) -> None:
    spec = numpy_spec(3000.0, n=3000, **{"comms.loss": "0.1"})
    monkeypatch.setattr(R, "memory_limit", lambda: R.Limit(GIB, "test container"))
    with pytest.raises(InvalidInput, match=r"comms\.loss.*swarm\.n_robots"):
        Engine(spec)  # type: ignore[arg-type]


# -- the refusals ---------------------------------------------------------------------------------


def test_a_million_in_the_default_square_is_refused_before_its_start(
    limit_4gib: None, no_start: None
) -> None:
    for call in (prepare, sb.simulate):
        with pytest.raises(InvalidInput) as got:
            call("paper-circle", {"swarm.n_robots": 1_000_000})
        msg = str(got.value)
        assert "init.spread" in msg and "1,235 others within 1.2 m" in msg, msg
        assert "4 GiB is available (test container)" in msg and "swarm.n_robots" in msg, msg


def test_the_million_example_fits_in_4_gib(limit_4gib: None) -> None:
    """examples/million.toml: about 0.6 GiB estimated (0.66 GiB peak measured in all)."""
    spec = prepare(MILLION).spec
    room = int(3.5 * GIB)  # 4 GiB less the interpreter and the built swarm
    R.check_memory(spec, available=room)
    R.check_memory(spec, available=room, figures=True)
    assert R.estimate(spec, figures=True).memory < GIB


def test_the_command_refuses_in_one_line(tmp_path: Path, limit_4gib: None, no_start: None) -> None:
    out = tmp_path / "m1"
    res = runner.invoke(app, ["run", "paper-circle", "--set", "swarm.n_robots=1000000",
                              "--out", str(out), "--no-figures"])  # fmt: skip
    assert res.exit_code == 2, res.output
    line = one_line(res.stderr)
    assert "init.spread" in line and "test container" in line and "swarm.n_robots" in line
    assert not out.exists()


def test_the_figures_of_a_large_swarm_are_counted(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """3000 robots, 601 recorded steps: the run fits in 600 MB, its figures (a line per
    robot) do not; --no-figures is the way out."""
    items = ["--set", "swarm.n_robots=3000", "--set", "init.spread=500",
             "--set", "formation.R_star=300", "--set", "sim.duration=60"]  # fmt: skip
    monkeypatch.setattr(R, "memory_limit", lambda: R.Limit(600 * MIB, "test container"))

    def refuse(self: Engine, *a: object, **k: object) -> None:
        raise AssertionError("the simulation started")

    monkeypatch.setattr(Engine, "run", refuse)
    res = runner.invoke(app, ["run", "paper-circle", *items, "--out", str(tmp_path / "r")])
    assert res.exit_code == 2, res.output
    line = one_line(res.stderr)
    assert "figures" in line and "--no-figures" in line, line
    spec = prepare("paper-circle", [s for s in items if s != "--set"]).spec
    R.check_memory(spec)  # without the figures it fits
