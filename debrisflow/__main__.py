"""``python -m debrisflow`` = the ``debrisflow`` command."""

from debrisflow.cli import main

if __name__ == "__main__":  # not when a worker process of a batch imports it (multiprocessing's spawn)
    main()
