"""
surfaces-rings
==============

Several surfaces summed, (5): two concentric rings around one centre, 8 robots on R* = 12 m and 16 on R* = 24 m, each ring evenly spread

From the command line (writes the run folder ``runs/surfaces-rings`` with its metrics and figures)::

    swarmband run surfaces-rings --out runs/surfaces-rings

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: f85c82243e2417d5 (sha256; the page is made again
# when the file changes).
run = sb.simulate("surfaces-rings")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("surfaces-rings-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "surfaces-rings.gif", max_frames=40)
