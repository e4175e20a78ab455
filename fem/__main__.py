from fem._cli import main

raise SystemExit(main())
