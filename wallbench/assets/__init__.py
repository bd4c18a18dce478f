"""Asset catalogues: what a card may name, below both the card validator and the scene builder.

* :mod:`~wallbench.assets.objects` — the object kinds (parameter dataclasses and builders), in
  one module per family;
* :mod:`~wallbench.assets.textures` — the look vocabulary, the texture catalogue and the default
  surface looks;
* :mod:`~wallbench.assets.pictograms` — the picture cards and arithmetic expressions, painted
  from the drawings in :mod:`~wallbench.assets.pictogram_table`;
* :mod:`~wallbench.assets.geoms` — the primitive-geom helper and collision classes the object
  builders and the robot share.

Nothing here imports the rest of wallbench.
"""
