"""`python -m afp_drake` is the `afp-drake` command."""

from afp_drake.cli import main

raise SystemExit(main())
