"""`python -m reuse`: the command line, through the workflow's fork server when there is one
(reuse/forkserver.py), ended without the interpreter's teardown."""

import os
import sys

from ._exit import exit_now
from .forkserver import ENV, OFF, request

_server = os.environ.get(ENV)
if _server and _server != OFF:
    _status = request(_server, sys.argv)
    if _status is not None:
        exit_now(_status)  # the forked command flushed and closed what it wrote

from .cli import main  # noqa: E402

exit_now(main())
