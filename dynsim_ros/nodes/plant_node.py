"""Generic plant node (placeholder until the node lands)."""
import sys


def _todo():
    """Report that the node is not built yet."""
    print('not implemented yet', file=sys.stderr)
    return 2


main_tank = main_two_tank = main_table = main_aircraft_pitch = main_lti = _todo
