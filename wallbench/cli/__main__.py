"""``python -m wallbench.cli``."""

from wallbench.cli import main

main()
