"""`python -m reuse`: the command line, ended without the interpreter's teardown."""

from .cli import exit_now, main

exit_now(main())
