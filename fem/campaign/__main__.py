"""``python -m fem.campaign run|status|export ...`` (the same commands as ``python -m fem campaign``)."""

from fem.campaign._cli import main

raise SystemExit(main())
