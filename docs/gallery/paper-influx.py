"""
paper-influx
============

Table III with (28) as printed (gamma as printed in (4)): 5 robots on a moving ellipse; 5 join (R* 12 -> 24 m), then fail and the rest return

From the command line (writes the run folder ``runs/paper-influx`` with its metrics and figures)::

    swarmband run paper-influx --out runs/paper-influx

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: a7d4e10ef5f1cf6e (sha256; the page is made again
# when the file changes).
run = sb.simulate("paper-influx")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("paper-influx-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "paper-influx.gif", max_frames=40)
