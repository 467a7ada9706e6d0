"""`python -m modes` = the `modes` command (no arguments: the demo scene)."""

from modes.cli import main

raise SystemExit(main())
