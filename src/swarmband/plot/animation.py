"""An animated GIF of a run: robots, band, centre and convoy vehicles, step by step."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.animation import FuncAnimation
from matplotlib.figure import Figure
from PIL import Image

from swarmband.errors import InvalidInput
from swarmband.plot._common import (
    Box,
    decimate,
    has_obstacles,
    new_figure,
    scenario_name,
    shared_view,
    step_box,
    union_box,
)
from swarmband.plot._common import apply_view as _apply_view
from swarmband.plot._scene import Scene
from swarmband.sim.trajectory import Trajectory

#: At most this many frames.
MAX_FRAMES = 150
#: Figure size (inches; the height follows the view) and resolution of the GIF: 400 pixels wide.
FIGSIZE = (5.0, 5.0)
GIF_DPI = 80
#: The GIF plays in about this many seconds (the frame rate is kept within 4..15 fps).
PLAY_SECONDS = 12.0


def _inside(b: Box, w: Box) -> bool:
    return w.x0 <= b.x0 and b.x1 <= w.x1 and w.y0 <= b.y0 and b.y1 <= w.y1


def _views(traj: Trajectory, ks: npt.NDArray[np.intp]) -> list[Box]:
    """One view per frame: a fixed one when the swarm stays about where it is, else a
    window that jumps along with it, each window covering the next tenth of the frames
    (few jumps: each means redrawing the axes)."""
    boxes = [step_box(traj, int(k)).padded(0.06) for k in ks]
    fixed = shared_view(boxes)
    if fixed is not None:
        return [fixed] * len(boxes)
    chunk = max(5, len(boxes) // 10)
    views: list[Box] = []
    while len(views) < len(boxes):
        i = len(views)
        window = union_box(boxes[i : i + chunk]).padded(0.05)
        views.append(window)
        while len(views) < len(boxes) and _inside(boxes[len(views)], window):
            views.append(window)
    return views


class _Frames:
    """The figure of the animation and how to show its i-th frame."""

    def __init__(self, traj: Trajectory, max_frames: int) -> None:
        if traj.n_steps == 0:
            raise InvalidInput("the trajectory has no recorded steps to draw")
        self.ks = decimate(traj.n_steps, max_frames)
        self.views = _views(traj, self.ks)
        w = max(max(v.width for v in self.views), 1e-9)
        self.aspect = float(np.clip(max(v.height for v in self.views) / w, 0.6, 1.3))
        # The figure's height follows the view; a fixed layout, since constrained layout
        # per frame would cost more than the drawing.
        width, extra = FIGSIZE[0], 1.45  # inches for the title, the x label and the legend
        axes_w = width * 0.82
        height = axes_w * self.aspect + extra
        self.fig = new_figure((width, height), dpi=GIF_DPI, constrained=False)
        self.fig.subplots_adjust(left=0.15, right=0.97, bottom=1.0 / height, top=1 - 0.4 / height)
        ax = self.fig.add_subplot(1, 1, 1)
        self.ax = ax
        self.scene = Scene(ax, traj, markersize=5.0)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(True, lw=0.5, color="0.82")
        inactive = bool((~np.asarray(traj.active, dtype=bool)).any())
        handles = self.scene.legend_handles(inactive=inactive, obstacles=has_obstacles(traj),
                                            path=False)
        keep = [h for h in handles if h in (self.scene.robots, self.scene.inactive,
                                            self.scene.obstacles, self.scene.rstar)]
        self.fig.legend(handles=keep, loc="lower center", ncols=min(len(keep), 2),
                        fontsize="x-small", frameon=False)
        self.name = scenario_name(traj)
        self.t = np.asarray(traj.t, dtype=np.float64)
        self.note = " (interrupted)" if traj.meta.get("interrupted") else ""
        self.title = ax.set_title("", fontsize="medium")

    def __len__(self) -> int:
        return int(self.ks.size)

    def show(self, i: int) -> list[Any]:
        k = int(self.ks[i])
        changed = self.scene.update(k)
        _apply_view(self.ax, self.views[i], self.aspect)
        self.title.set_text(f"{self.name}: t = {self.t[k]:.1f} s{self.note}")
        return [*changed, self.title]


def make_animation(traj: Trajectory, max_frames: int = MAX_FRAMES) -> tuple[Figure, FuncAnimation]:
    """The figure and a FuncAnimation over at most ``max_frames`` evenly spaced steps
    (for interactive use; :func:`write_gif` writes the file).

    Raises:
        ValueError: the trajectory has no recorded steps.
    """
    frames = _Frames(traj, max_frames)
    frames.show(0)
    anim = FuncAnimation(frames.fig, frames.show, frames=len(frames), blit=False, repeat=False)
    return frames.fig, anim


def _palette(rgb: Image.Image) -> Image.Image:
    """A palette for every frame: white, black and the first frame's main colours.

    Near-white colours are left out: Pillow maps to a palette through a coarse colour
    cache, which would otherwise paint the white background a shade of grey.
    """
    q = rgb.quantize(colors=64, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    flat = (q.getpalette() or [])[: 64 * 3]
    colours = [255, 255, 255, 0, 0, 0]
    for i in range(0, len(flat) - 2, 3):
        c = flat[i : i + 3]
        if min(c) < 236 and max(c) > 12:
            colours += c
    pal = Image.new("P", (1, 1))
    pal.putpalette(colours + [0] * (768 - len(colours)))
    return pal


def _frame_image(canvas: Any, palette: Image.Image | None) -> tuple[Image.Image, Image.Image]:
    """The canvas as a palette image (what a GIF frame holds) and the palette used."""
    rgba = np.asarray(canvas.buffer_rgba())
    rgb = Image.fromarray(np.ascontiguousarray(rgba[..., :3]))
    if palette is None:
        palette = _palette(rgb)
    return rgb.quantize(palette=palette, dither=Image.Dither.NONE), palette


def write_gif(traj: Trajectory, path: str | Path, max_frames: int = MAX_FRAMES) -> Path:
    """Write the animation of ``traj`` as a GIF (about 400 x 400 pixels) and return its path.

    At most ``max_frames`` frames, evenly spaced over the run, played in about
    :data:`PLAY_SECONDS` seconds (4 to 15 frames a second). The axes are drawn once per
    view and only the moving marks per frame (blitting), then Pillow writes the GIF.

    Raises:
        ValueError: the trajectory has no recorded steps.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    frames = _Frames(traj, max_frames)
    fps = float(np.clip(len(frames) / PLAY_SECONDS, 4.0, 15.0))
    fig, ax = frames.fig, frames.ax
    canvas: Any = fig.canvas  # FigureCanvasAgg (new_figure); its blitting API is untyped
    moving = [*frames.scene.update(int(frames.ks[0])), frames.title]
    for a in moving:
        a.set_animated(True)
    images: list[Image.Image] = []
    background: Any = None
    palette: Image.Image | None = None
    view: Box | None = None
    for i in range(len(frames)):
        changed = frames.show(i)
        if background is None or frames.views[i] != view:
            view = frames.views[i]
            canvas.draw()  # the static part: axes, ticks, grid, legend
            background = canvas.copy_from_bbox(fig.bbox)
        canvas.restore_region(background)
        for a in changed:
            ax.draw_artist(a)
        image, palette = _frame_image(canvas, palette)
        images.append(image)
    images[0].save(out, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000.0 / fps), loop=0, disposal=1, optimize=False)
    return out
