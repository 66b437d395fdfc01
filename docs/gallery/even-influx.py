"""
even-influx
===========

Table III with the even-spacing controller: 5 robots, 5 join (R* 12 -> 24 m), then fail; the ring re-spreads after each change

From the command line (writes the run folder ``runs/even-influx`` with its metrics and figures)::

    swarmband run even-influx --out runs/even-influx

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 6bd887b35c4a06e8 (sha256; the page is made again
# when the file changes).
run = sb.simulate("even-influx")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("even-influx-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "even-influx.gif", max_frames=40)
