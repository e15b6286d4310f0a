"""The ``roughjam`` command: one module per subcommand (``jam``, ``sweep``, ``figures``,
``draw``, ``export``).

Bad input gives one line on standard error naming the parameter, exit status 2,
and no file.  A jam that fails prints its reason and exits with status 1.
"""
from .main import build_parser, main
from .usage import UsageError

__all__ = ["UsageError", "build_parser", "main"]
