"""The learned cable tracer: a small segmentation network (torch, CPU) whose cable mask
feeds the skeleton-graph walk of :mod:`craft_ui.annotate.walk`.

- :mod:`.model`: the network (imports torch);
- :mod:`.data`: training images from the project's renderer with randomised colours,
  lighting, shadows, clutter, blur, noise and tilt (numpy only);
- :mod:`.train`: ``python -m craft_ui.annotate.learned.train`` reproduces the shipped
  weights (``cable_net.pt``);
- :mod:`.segmenter`: loads the weights and turns an image into a cable mask.

Nothing here imports torch until the learned tracer is used (the ``learned`` extra).
"""

WEIGHTS_FILE = "cable_net.pt"
"""The shipped weights, beside this file (package data)."""

NET_CABLE_WIDTH_PX = 3.0
"""Cable width, pixels, in the image the network sees (the segmenter resizes to it)."""
