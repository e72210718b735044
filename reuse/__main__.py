"""`python -m reuse`: the command line, ended without the interpreter's teardown."""

from ._exit import exit_now
from .cli import main

exit_now(main())
