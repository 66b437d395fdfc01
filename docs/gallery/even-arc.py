"""
even-arc
========

Section IV-B with the even-spacing controller: 10 robots spread evenly over half of a circle of R* = 100 m (arc_fraction 0.5)

From the command line (writes the run folder ``runs/even-arc`` with its metrics and figures)::

    swarmband run even-arc --out runs/even-arc

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 8de49d89fbd420e3 (sha256; the page is made again
# when the file changes).
run = sb.simulate("even-arc")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("even-arc-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "even-arc.gif", max_frames=40)
