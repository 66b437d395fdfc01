"""
skinny-line
===========

Section IV-C, (30), Fig. 9: 8 unicycles trapped in a skinny ellipse (gamma 0.02) along a moving centre: a line; a large gamma gives an offset (staggered) line

From the command line (writes the run folder ``runs/skinny-line`` with its metrics and figures)::

    swarmband run skinny-line --out runs/skinny-line

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 50a3634fd2ee27e9 (sha256; the page is made again
# when the file changes).
run = sb.simulate("skinny-line")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("skinny-line-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "skinny-line.gif", max_frames=40)
