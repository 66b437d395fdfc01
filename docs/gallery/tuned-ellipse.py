"""
tuned-ellipse
=============

Table II ellipse with dR_avoid re-chosen (10.5 m, not the printed 4.4 m): 10 robots spread evenly on an ellipse of semi-axes 24 m and 12 m

From the command line (writes the run folder ``runs/tuned-ellipse`` with its metrics and figures)::

    swarmband run tuned-ellipse --out runs/tuned-ellipse

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 38d15666d9ccac49 (sha256; the page is made again
# when the file changes).
run = sb.simulate("tuned-ellipse")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("tuned-ellipse-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "tuned-ellipse.gif", max_frames=40)
