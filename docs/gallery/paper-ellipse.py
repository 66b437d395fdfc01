"""
paper-ellipse
=============

Table II ellipse as printed: dR_avoid = 4.4 m in the printed square root of (25), gamma as printed in (4) (semi-axes 24 m and 48 m); 10 robots from random starts reach the band and spread

From the command line (writes the run folder ``runs/paper-ellipse`` with its metrics and figures)::

    swarmband run paper-ellipse --out runs/paper-ellipse

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: f0c2e0e30bd85130 (sha256; the page is made again
# when the file changes).
run = sb.simulate("paper-ellipse")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("paper-ellipse-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "paper-ellipse.gif", max_frames=40)
