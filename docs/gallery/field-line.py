"""
field-line
==========

Table IV line: 3 UGVs, leader-follower; alpha follows the centre, each beta its predecessor, ~10 m apart

From the command line (writes the run folder ``runs/field-line`` with its metrics and figures)::

    swarmband run field-line --out runs/field-line

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: 2168176fd2539c72 (sha256; the page is made again
# when the file changes).
run = sb.simulate("field-line")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("field-line-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "field-line.gif", max_frames=40)
