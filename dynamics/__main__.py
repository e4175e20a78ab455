"""``python -m dynamics``: see :mod:`dynamics._cli`."""

from dynamics._cli import main

raise SystemExit(main())
