"""``python -m debrisflow`` = the ``debrisflow`` command."""

from debrisflow.cli import main

main()
