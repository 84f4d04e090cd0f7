"""``python -m tage_data``: the ``tage`` command line (torchrun needs a module to run)."""

from .cli import main

main()
