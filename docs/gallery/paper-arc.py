"""
paper-arc
=========

Table II arc as printed (the printed square root of (25)): 10 robots gather on the front of a circle of R* = 100 m, over about 0.45 of it (N_perp off once they are equally dispersed, Section V-A)

From the command line (writes the run folder ``runs/paper-arc`` with its metrics and figures)::

    swarmband run paper-arc --out runs/paper-arc

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 814bac783790e77e (sha256; the page is made again
# when the file changes).
run = sb.simulate("paper-arc")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("paper-arc-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "paper-arc.gif", max_frames=40)
