"""
obstacle-pass
=============

Section VI, observation 3: the Table II ellipse (dR_avoid 10.5 m) moves past a large static obstacle on its band; the swarm's centre leaves the formation centre, then returns

From the command line (writes the run folder ``runs/obstacle-pass`` with its metrics and figures)::

    swarmband run obstacle-pass --out runs/obstacle-pass

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 23aed1bf8c1bea2d (sha256; the page is made again
# when the file changes).
run = sb.simulate("obstacle-pass")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("obstacle-pass-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "obstacle-pass.gif", max_frames=40)
