"""`python -m reuse`: the command line, through the workflow's fork server when there is one
(reuse/forkserver.py), ended without the interpreter's teardown."""

import os
import sys

from .forkserver import ENV, OFF, leave, request

_server = os.environ.get(ENV)
if _server and _server != OFF:
    _status = request(_server, sys.argv)
    if _status is not None:
        leave(_status)  # the forked command flushed and closed what it wrote

from .cli import exit_now, main  # noqa: E402

exit_now(main())
