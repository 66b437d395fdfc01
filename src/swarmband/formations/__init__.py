"""Layer 1: formation parameters, shapes and parameter selection (Section IV)."""

from swarmband.formations.formation import SHAPES, Formation, Shape
from swarmband.formations.presets import PRESETS, Preset, get_preset
from swarmband.formations.selection import DispersionWarning, check_dispersion, propose
from swarmband.formations.shapes import arc, circle, ellipse, line
from swarmband.formations.surfaces import Surfaces

__all__ = [
    "PRESETS",
    "SHAPES",
    "DispersionWarning",
    "Formation",
    "Preset",
    "Shape",
    "Surfaces",
    "arc",
    "check_dispersion",
    "circle",
    "ellipse",
    "get_preset",
    "line",
    "propose",
]
