"""Figures: draw_all's files, the field figure's arrows, and the `plot` / `field` commands."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.quiver import Quiver
from PIL import Image
from typer.testing import CliRunner

import swarmband
import swarmband.scenarios as S
import swarmband.sim as sim
from swarmband.cli import app
from swarmband.fields import outward_normal, to_formation_frame
from swarmband.formations import Formation, get_preset
from swarmband.io import FIGURES, write_run
from swarmband.metrics import all_metrics
from swarmband.plot import (
    FILES,
    distances_figure,
    draw_all,
    field_figure,
    field_grid,
    nearest_neighbour_distances,
    parameters_figure,
    paths3d_figure,
    snapshot_steps,
    snapshots_figure,
)
from swarmband.plot._common import DPI
from swarmband.plot.animation import GIF_DPI, write_gif
from swarmband.sim.trajectory import Trajectory

runner = CliRunner()
PNG_KINDS = ("snapshots", "parameters", "distances", "paths3d")


@pytest.fixture(scope="module")
def short_run() -> tuple[Trajectory, S.Loaded]:
    loaded = S.load("paper-ellipse", ["sim.duration=5", "sim.record_every=2"])
    return sim.simulate(S.build(loaded.scenario, loaded.source)), loaded


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory, short_run: Any) -> Path:
    traj, loaded = short_run
    folder = tmp_path_factory.mktemp("run") / "ellipse"
    write_run(folder, traj, S.resolved_toml(loaded.scenario), all_metrics(traj),
              swarmband.__version__)
    return folder


def assert_one_line_error(result: Any) -> str:
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("swarmband: error: ")
    assert "Traceback" not in result.stderr
    return lines[0]


def png_size(path: Path) -> tuple[int, int]:
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.format == "PNG"
        return im.size


# --- draw_all ----------------------------------------------------------------------------


def test_draw_all_writes_every_figure(tmp_path: Path, short_run: Any) -> None:
    traj, loaded = short_run
    formation = loaded.scenario.formation.formation()
    paths = draw_all(traj, tmp_path / "figs", formation=formation)
    assert [p.name for p in paths] == list(FILES.values())
    makers = {"snapshots": snapshots_figure, "parameters": parameters_figure,
              "distances": distances_figure, "paths3d": paths3d_figure}
    for kind in PNG_KINDS:
        path = tmp_path / "figs" / FILES[kind]
        assert path.stat().st_size > 10_000, kind
        w, h = (makers[kind](traj).get_size_inches() * DPI).round().astype(int)
        assert png_size(path) == (w, h), kind
    w, h = (field_figure(formation).get_size_inches() * DPI).round().astype(int)
    assert png_size(tmp_path / "figs" / FILES["field"]) == (w, h)
    with Image.open(tmp_path / "figs" / FILES["animation"]) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == traj.n_steps  # 26 recorded steps, under the 150-frame cap
        assert gif.size[0] == round(5.0 * GIF_DPI)


def test_draw_all_without_formation_or_steps(tmp_path: Path, short_run: Any) -> None:
    traj, _ = short_run
    one = dataclasses.replace(
        traj, t=traj.t[:1], pos=traj.pos[:1], heading=traj.heading[:1], speed=traj.speed[:1],
        active=traj.active[:1], formation={k: v[:1] for k, v in traj.formation.items()},
        obstacles=traj.obstacles[:1],
    )
    assert [p.name for p in draw_all(one, tmp_path / "one")] == [FILES["snapshots"]]
    empty = dataclasses.replace(
        one, t=traj.t[:0], pos=traj.pos[:0], heading=traj.heading[:0], speed=traj.speed[:0],
        active=traj.active[:0], formation={k: v[:0] for k, v in traj.formation.items()},
        obstacles=traj.obstacles[:0],
    )
    assert draw_all(empty, tmp_path / "empty") == []


def test_gif_frames_are_capped(tmp_path: Path, short_run: Any) -> None:
    traj, _ = short_run
    with Image.open(write_gif(traj, tmp_path / "a.gif", max_frames=7)) as gif:
        assert gif.n_frames == 7


# --- what the figures show ----------------------------------------------------------------


def test_snapshot_steps_spread_over_the_run(short_run: Any) -> None:
    traj, _ = short_run
    ks = snapshot_steps(traj)
    assert ks[0] == 0 and ks[-1] == traj.n_steps - 1 and len(ks) == 4
    assert ks == sorted(ks)


def test_titles_name_the_scenario_and_an_interruption(short_run: Any) -> None:
    traj, _ = short_run
    active = traj.active.copy()
    active[:, 0] = False  # robot 0 never takes part: drawn hollow, in the legend
    cut = dataclasses.replace(traj, active=active, meta={**traj.meta, "interrupted": True})
    fig = snapshots_figure(cut)
    title = fig.get_suptitle()
    assert "paper-ellipse" in title
    assert f"interrupted at t = {traj.t[-1]:.1f} s" in title
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert any("inactive" in s for s in labels)
    assert "interrupted" in parameters_figure(cut).get_suptitle()
    assert "interrupted" not in parameters_figure(traj).get_suptitle()


def test_nearest_neighbour_distances_match_brute_force(short_run: Any) -> None:
    traj, _ = short_run
    nn = nearest_neighbour_distances(traj)
    for k in (0, traj.n_steps - 1):
        p = traj.pos[k]
        d = np.linalg.norm(p[:, None] - p[None], axis=-1)
        np.fill_diagonal(d, np.inf)
        np.testing.assert_allclose(nn[k], d.min(axis=1))


def test_distances_of_a_small_swarm_show_every_pair(short_run: Any) -> None:
    traj, _ = short_run
    three = dataclasses.replace(traj, pos=traj.pos[:, :3], heading=traj.heading[:, :3],
                                speed=traj.speed[:, :3], active=traj.active[:, :3],
                                vehicle_radius=traj.vehicle_radius[:3])
    ax = distances_figure(three).axes[0]
    labels = ax.get_legend_handles_labels()[1]
    assert {"robots 0–1", "robots 0–2", "robots 1–2"} <= set(labels)
    line = next(ln for ln in ax.get_lines() if ln.get_label() == "robots 1–2")
    expected = np.linalg.norm(traj.pos[:, 1] - traj.pos[:, 2], axis=-1)
    np.testing.assert_allclose(np.asarray(line.get_ydata(), dtype=float), expected)


@pytest.mark.parametrize(
    "formation",
    [
        get_preset("paper-ellipse").formation,
        Formation(R_star=20.0, gamma=0.4, dR_in=3.0, dR_out=1.0, dR_avoid=4.0, heading=0.6,
                  center=(50.0, -20.0)),
    ],
    ids=["paper-ellipse", "rotated-offset"],
)
def test_field_arrows_point_in_outside_and_out_inside(formation: Formation) -> None:
    g = field_grid(formation)
    p = np.stack([g.x.ravel(), g.y.ravel()], axis=-1)
    v = np.stack([g.u.ravel(), g.v.ravel()], axis=-1)
    pf = to_formation_frame(p, formation.center, formation.heading)
    n_world = outward_normal(pf, formation.gamma) @ np.array(
        [[np.cos(formation.heading), np.sin(formation.heading)],
         [-np.sin(formation.heading), np.cos(formation.heading)]]
    )  # row vectors rotated by +heading: the formation frame's normal in the world frame
    radial = np.sum(v * n_world, axis=-1)
    np.testing.assert_allclose(radial, g.radial.ravel(), atol=1e-12)
    r = g.r.ravel()
    outside = r > formation.R_out
    inside = (r < formation.R_in) & (r > 1e-9)
    assert outside.sum() > 50 and inside.sum() > 20
    assert np.all(radial[outside] < 0.0)  # pulled in
    assert np.all(radial[inside] > 0.0)  # pushed out
    # ... and the figure draws exactly these arrows
    fig = field_figure(formation, name="test")
    quivers = [c for ax in fig.axes for c in ax.collections if isinstance(c, Quiver)]
    grid_q = next(q for q in quivers if q.N == g.u.size)
    np.testing.assert_allclose(np.asarray(grid_q.U).ravel(), g.u.ravel())
    np.testing.assert_allclose(np.asarray(grid_q.V).ravel(), g.v.ravel())


def test_the_parts_of_the_field_are_drawn_apart() -> None:
    """Figs. 4(a)-(c) and 5: G+ points to the centre, G- away, the perpendicular field is
    normal to both, and Fig. 5's arrows are (23) with N_perp off: W(r) n, out inside R_in and
    in outside R_out; a line has no such parts."""
    from swarmband.fields import formation_field
    from swarmband.formations import PRESETS
    from swarmband.plot import gradient_fields_figure

    f = PRESETS["paper-ellipse"].formation
    fig = gradient_fields_figure(f, name="test")
    quivers = [next(c for c in ax.collections if isinstance(c, Quiver)) for ax in fig.axes]
    assert len(quivers) == 4
    g_in, g_out, perp, combined = (
        np.column_stack([np.asarray(q.U).ravel(), np.asarray(q.V).ravel()]) for q in quivers
    )
    p = np.asarray(quivers[0].get_offsets())
    np.testing.assert_allclose(g_in, -g_out)
    np.testing.assert_allclose(np.sum(g_in * perp, axis=1), 0.0, atol=1e-12)
    away = np.linalg.norm(p - np.asarray(f.center), axis=1) > 1.0  # (the normal is 0 there)
    np.testing.assert_allclose(np.linalg.norm(g_in[away], axis=1), 1.0)
    assert np.all(np.sum(g_in[away] * (np.asarray(f.center) - p[away]), axis=1) > 0)
    want = formation_field(p, f.center, f.heading, f.field_params(), perp=0.0)
    np.testing.assert_allclose(combined, want)
    with pytest.raises(ValueError, match="line"):
        gradient_fields_figure(Formation(shape="line", R_star=20.0, gamma=0.05, dR_avoid=3.0))


# --- the command line ---------------------------------------------------------------------


def test_plot_command_redraws_a_run_folder(run_folder: Path) -> None:
    figures = run_folder / FIGURES
    for f in figures.glob("*"):
        f.unlink()
    result = runner.invoke(app, ["plot", str(run_folder)])
    assert result.exit_code == 0, result.stderr
    printed = result.stdout.split()
    assert printed == [str(figures / name) for name in FILES.values()]
    for name in FILES.values():
        assert (figures / name).stat().st_size > 0


@pytest.mark.parametrize("make", ["missing", "empty", "file"])
def test_plot_command_bad_folder(tmp_path: Path, make: str) -> None:
    target = tmp_path / "x"
    if make == "empty":
        target.mkdir()
    elif make == "file":
        target.write_text("not a run folder")
    line = assert_one_line_error(runner.invoke(app, ["plot", str(target)]))
    assert str(target) in line


@pytest.mark.parametrize("name", ["paper-influx", "field-line"])
def test_field_command_writes_the_figure(tmp_path: Path, name: str) -> None:
    out = tmp_path / "sub" / f"{name}.png"
    result = runner.invoke(app, ["field", name, "--out", str(out)])
    assert result.exit_code == 0, result.stderr
    assert result.stdout.strip() == str(out)
    w, h = png_size(out)
    assert w > 1000 and h > 500


def test_field_command_reads_a_scenario_file(tmp_path: Path) -> None:
    src = tmp_path / "mine.toml"
    src.write_text(S.builtin_text("paper-circle"), encoding="utf-8")
    out = tmp_path / "circle.png"
    result = runner.invoke(app, ["field", str(src), "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    assert out.stat().st_size > 10_000


def test_field_command_never_overwrites_a_file_without_force(tmp_path: Path) -> None:
    out = tmp_path / "mine.png"
    out.write_bytes(b"a figure of my own")
    line = assert_one_line_error(runner.invoke(app, ["field", "paper-circle", "--out", str(out)]))
    assert str(out) in line and "--force" in line
    assert out.read_bytes() == b"a figure of my own"
    folder = runner.invoke(app, ["field", "paper-circle", "--out", str(tmp_path)])
    line = assert_one_line_error(folder)
    assert "folder" in line
    result = runner.invoke(app, ["field", "paper-circle", "--out", str(out), "--force"])
    assert result.exit_code == 0, result.stderr
    assert png_size(out)[0] > 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.png"]  # no part file left
    bad = tmp_path / "field.xyz"
    line = assert_one_line_error(runner.invoke(app, ["field", "paper-circle", "--out", str(bad)]))
    assert ".xyz" in line and "png" in line and not bad.exists()


def test_field_command_unknown_name(tmp_path: Path) -> None:
    out = tmp_path / "never.png"
    line = assert_one_line_error(runner.invoke(app, ["field", "paper-elipse", "--out", str(out)]))
    assert "paper-elipse" in line and "known names" in line
    for known in ("paper-ellipse", "paper-influx", "field-line"):
        assert known in line
    assert not out.exists()
