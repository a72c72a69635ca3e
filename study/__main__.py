"""``python -m study``: the package's command line (see ``study.cli``)."""
import os
import sys

from study.cli import main
from study.exits import EXIT_INTERRUPTED

code = main()
if code == EXIT_INTERRUPTED:
    # Ctrl-C must end the process within a second: the outputs are settled and the streams are
    # flushed, so skip the interpreter's teardown (freeing the Exudyn system takes seconds).
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
raise SystemExit(code)
