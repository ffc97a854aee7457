"""What the command-line tools share: one-line usage errors."""

import argparse


def one_line(text):
    """Return ``text`` on one line."""
    return ' '.join(str(text).split())


class OneLineParser(argparse.ArgumentParser):
    """Argument parser whose usage errors are one ``PROG: error:`` line and exit status 2."""

    def error(self, message):
        """Print one error line (pointing at ``--help``) and exit with status 2."""
        self.exit(2, f'{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n')
