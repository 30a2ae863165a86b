"""``python -m inquire_opt.cli``: the ``inquire-opt`` command."""

import sys

from inquire_opt.cli import main

sys.exit(main())
