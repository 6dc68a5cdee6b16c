"""``python -m formation``: the command line (see :mod:`formation.cli`)."""

from .cli import main

raise SystemExit(main())
