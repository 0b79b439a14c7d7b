"""`python -m granpois`: the command line (granpois.cli), as the `granpois` script runs it."""

from .cli import main

main()
