"""
even-circle
===========

25 unicycles on a circle nobody tuned (R* = 30 m, dR_avoid 0.9 of the bound (29)), spread evenly by the even-spacing controller

From the command line (writes the run folder ``runs/even-circle`` with its metrics and figures)::

    swarmband run even-circle --out runs/even-circle

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 41e98619e24b0e6d (sha256; the page is made again
# when the file changes).
run = sb.simulate("even-circle")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("even-circle-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "even-circle.gif", max_frames=40)
