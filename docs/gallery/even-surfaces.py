"""
even-surfaces
=============

Several surfaces with the even mode: two rings around one centre, 10 unicycles on R* = 15 m and 20 on R* = 30 m, dR_avoid nobody tuned (3 m), each ring spread evenly among its own robots

From the command line (writes the run folder ``runs/even-surfaces`` with its metrics and figures)::

    swarmband run even-surfaces --out runs/even-surfaces

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 175f35c3746454b6 (sha256; the page is made again
# when the file changes).
run = sb.simulate("even-surfaces")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("even-surfaces-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "even-surfaces.gif", max_frames=40)
