"""``python -m inquire_opt.cli``: the ``inquire-opt`` command."""

from inquire_opt.cli import console_main

console_main()
