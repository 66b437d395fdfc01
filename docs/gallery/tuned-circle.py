"""
tuned-circle
============

Table II circle with dR_avoid re-chosen (6.8 m, not the printed 3 m): 10 robots settle evenly on a circle of R* = 12 m

From the command line (writes the run folder ``runs/tuned-circle`` with its metrics and figures)::

    swarmband run tuned-circle --out runs/tuned-circle

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: ea0e5a95644745d3 (sha256; the page is made again
# when the file changes).
run = sb.simulate("tuned-circle")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("tuned-circle-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "tuned-circle.gif", max_frames=40)
