"""``python -m carol``: see :mod:`carol.cli`."""

from carol.cli import main

if __name__ == "__main__":
    main()
