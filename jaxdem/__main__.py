"""``python -m jaxdem``: the command line of :mod:`jaxdem.cli`."""

from jaxdem.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
