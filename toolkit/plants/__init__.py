"""The plants layer: a plant is a file (:mod:`toolkit.plants.model` is its language), like a design.

The paper's unicycle is the first plant file (``toolkit/plants/library/unicycle.py``).  The engines' forms of a plant
are generated from it (:mod:`toolkit.plants.forms`), its exact step is checked against its dynamics
(:mod:`toolkit.plants.check`), and :func:`~toolkit.plants.files.load_plant` loads one by name or path (a user's file in
a child process that only states it).
"""

from toolkit.plants.model import Plant, PlantError

__all__ = ["Plant", "PlantError"]
