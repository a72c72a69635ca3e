"""``python -m study``: the package's command line (see ``study.cli``)."""
from study.cli import main

raise SystemExit(main())
