"""``python -m puu2r_viz``: the command line (see ``puu2r_viz.cli``)."""

from .cli import main

raise SystemExit(main())
