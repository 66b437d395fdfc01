"""
field-ellipse
=============

Table IV ellipse with (28) as printed: 4 Ackermann UGVs with noisy GPS hold a 7 m ellipse around a moving centre, trailing it

From the command line (writes the run folder ``runs/field-ellipse`` with its metrics and figures)::

    swarmband run field-ellipse --out runs/field-ellipse

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: cd659c7f773bd6ba (sha256; the page is made again
# when the file changes).
run = sb.simulate("field-ellipse")
for key, value in run.metrics.items():
    print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("field-ellipse-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "field-ellipse.gif", max_frames=40)
