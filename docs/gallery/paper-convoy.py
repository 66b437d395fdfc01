"""
paper-convoy
============

Section V-C with (28) as printed: 40 robots on an ellipse that follows a 3-vehicle convoy trail it, bunched behind (center.feedforward = true, the remedy of Section VI-C, holds them in the band)

From the command line (writes the run folder ``runs/paper-convoy`` with its metrics and figures)::

    swarmband run paper-convoy --out runs/paper-convoy

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 13b7f6f3538f7038 (sha256; the page is made again
# when the file changes).
run = sb.simulate("paper-convoy")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("paper-convoy-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "paper-convoy.gif", max_frames=40)
