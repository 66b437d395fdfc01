"""
paper-circle
============

Table II circle as printed: dR_avoid = 3 m in the printed square root of (25); 10 robots spread evenly on a circle of R* = 12 m, the last of them reaching the band after 36-50 s

From the command line (writes the run folder ``runs/paper-circle`` with its metrics and figures)::

    swarmband run paper-circle --out runs/paper-circle

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 9455b8b6312029ce (sha256; the page is made again
# when the file changes).
run = sb.simulate("paper-circle")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("paper-circle-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "paper-circle.gif", max_frames=40)
