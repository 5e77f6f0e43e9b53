"""``python -m shipcolav``: see ``shipcolav.cli``."""

from shipcolav.cli import main

raise SystemExit(main())
