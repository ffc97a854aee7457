"""
Optional libraries: imported by the feature that needs them, one clear line when missing.

The core needs numpy, scipy and yaml only.  Recording and reading bags need
``mcap``, plots ``matplotlib``, FMU plants ``fmpy``; a command that does not
use the feature runs without the library.  :func:`require` imports one and
raises :class:`MissingLibrary`, whose message names the feature, the library
and how to install it (``doc/install.md``).
"""

import importlib

#: How to install each optional library: its rosdep key (``''`` when it has none) and pip.
OPTIONAL = {
    'mcap': ('', 'pip install mcap'),
    'matplotlib': ('python3-matplotlib', 'pip install matplotlib'),
    'fmpy': ('', 'pip install fmpy'),
}


class MissingLibrary(ImportError, ValueError):
    """
    An optional library a feature needs is not installed; the message says how to get it.

    Also a ValueError: a command refuses the feature as it refuses a bad argument.
    """

    def __init__(self, library: str, feature: str):
        key, pip = OPTIONAL[library]
        how = (f'sudo apt install {key} (rosdep key {key}) or {pip}' if key else
               f'{pip} (it has no rosdep key)')
        super().__init__(f"{feature} needs the Python package '{library}', which is not "
                         f'installed: {how}; see doc/install.md', name=library)
        self.library = library


def require(library: str, feature: str):
    """
    Return the module ``library``, imported, for ``feature`` (as the user names it).

    Raises
    ------
    MissingLibrary
        When it cannot be imported.

    """
    try:
        return importlib.import_module(library)
    except ImportError:
        raise MissingLibrary(library, feature) from None
