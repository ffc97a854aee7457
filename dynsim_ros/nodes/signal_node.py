"""Placeholder until this entry point lands."""
import sys


def main():
    """Report that this entry point is not built yet."""
    print('not implemented yet', file=sys.stderr)
    return 2
