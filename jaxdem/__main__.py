"""``python -m jaxdem``: the command line of :mod:`jaxdem.cli`."""

from jaxdem.cli import main

raise SystemExit(main())
