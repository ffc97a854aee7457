"""What the command-line tools share: one-line usage errors, the plant arguments."""

import argparse

from dynsim_ros.models import MODELS

#: Epilog of a plant command (``simulate``, ``advise``).
PLANT_EPILOG = 'Exit status: 0 on success, 2 for a bad argument (one error line).'


def one_line(text):
    """Return ``text`` on one line."""
    return ' '.join(str(text).split())


class OneLineParser(argparse.ArgumentParser):
    """Argument parser whose usage errors are one ``PROG: error:`` line and exit status 2."""

    def error(self, message):
        """Print one error line (pointing at ``--help``) and exit with status 2."""
        self.exit(2, f'{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n')


def plant_parser(prog, description, params_help, set_help):
    """
    Return a :class:`OneLineParser` with a plant command's first arguments.

    ``PLANT`` (a name of the plant registry), ``--params-file FILE`` and
    ``--set NAME=VALUE`` (repeatable), read by
    :func:`dynsim_ros.cli.simulate.resolve_values`; ``params_help`` and
    ``set_help`` say what the command takes from them.
    """
    parser = OneLineParser(prog=prog, description=description, epilog=PLANT_EPILOG)
    parser.add_argument('plant', metavar='PLANT', choices=tuple(MODELS),
                        help='one of ' + ', '.join(MODELS))
    parser.add_argument('--params-file', metavar='FILE', help=params_help)
    parser.add_argument('--set', metavar='NAME=VALUE', action='append', default=[],
                        help=set_help)
    return parser
