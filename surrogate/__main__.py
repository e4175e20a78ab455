"""``python -m surrogate``: see :mod:`surrogate._cli`."""

from surrogate._cli import main

raise SystemExit(main())
