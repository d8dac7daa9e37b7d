"""``python -m xytable_bringup.cli``: what ./xytable runs after bootstrapping."""
from xytable_bringup.cli import main

raise SystemExit(main())
