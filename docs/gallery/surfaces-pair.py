"""
surfaces-pair
=============

Several surfaces summed, (5): two ellipses side by side around a moving centre, 6 robots on each, carried and spread together

From the command line (writes the run folder ``runs/surfaces-pair`` with its metrics and figures)::

    swarmband run surfaces-pair --out runs/surfaces-pair

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 352036c23b8451d8 (sha256; the page is made again
# when the file changes).
run = sb.simulate("surfaces-pair")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("surfaces-pair-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "surfaces-pair.gif", max_frames=40)
