"""``python -m jaxdem``: the command line of :mod:`jaxdem.cli`."""

from .cli import main

raise SystemExit(main())
