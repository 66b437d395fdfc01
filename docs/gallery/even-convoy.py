"""
even-convoy
===========

Section V-C with the even-spacing controller: 40 robots spread evenly around a 3-vehicle convoy

From the command line (writes the run folder ``runs/even-convoy`` with its metrics and figures)::

    swarmband run even-convoy --out runs/even-convoy

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 71b047af2e5a7c8f (sha256; the page is made again
# when the file changes).
run = sb.simulate("even-convoy")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("even-convoy-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "even-convoy.gif", max_frames=40)
