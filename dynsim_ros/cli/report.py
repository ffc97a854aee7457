"""``report``: the loop report of a recorded run (placeholder until wired)."""

import sys


def main(argv=None):
    """Run ``report``."""
    return 2


if __name__ == '__main__':
    sys.exit(main())
