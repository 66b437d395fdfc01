"""
even-holes
==========

Holes refilled: 20 robots spread evenly on a circle, 5 of them fail at once at t = 60 s; the even mode closes the gaps (the paper's field closes them too once N_perp is off, and leaves them with N_perp on)

From the command line (writes the run folder ``runs/even-holes`` with its metrics and figures)::

    swarmband run even-holes --out runs/even-holes

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 5c4301e23dfd584c (sha256; the page is made again
# when the file changes).
run = sb.simulate("even-holes")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("even-holes-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "even-holes.gif", max_frames=40)
