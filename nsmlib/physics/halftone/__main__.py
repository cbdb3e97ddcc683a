"""``python -m nsmlib.physics.halftone``: regenerate ``nsmlib/physics/data/inks.json``."""

from nsmlib.physics.halftone.inks import main

main()
