"""``python -m swarmband``: the same as the ``swarmband`` command."""

from swarmband.cli import main

if __name__ == "__main__":
    main()
