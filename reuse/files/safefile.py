"""What a user names on the command line is opened with care.

- An input must be a regular file. It is opened with O_NONBLOCK and checked with fstat before
  any read, so a FIFO, a device or a socket is refused at once instead of blocking or reading
  without end; a file read whole is read only up to a bound.
- An output must be absent or a regular file: the rename of an atomic write would replace a
  device node, a FIFO or a symbolic link itself. Its name must be UTF-8 (pyarrow and the
  JSON metadata that records paths take only text).
- A size that implies more memory than the machine has is refused before any work.
"""

from __future__ import annotations

import errno
import fcntl
import os
import stat
from pathlib import Path

from ..errors import InputError, OutputError, ReuseError

KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
         (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"), (stat.S_ISLNK, "a symbolic link"))


def kind_of(mode: int) -> str:
    return next((name for test, name in KINDS if test(mode)), "not a regular file")


def why(exc: OSError) -> str:
    if exc.errno == errno.ELOOP:
        return "a loop of symbolic links"
    if exc.errno == errno.ENOENT:
        return "no such file"
    return exc.strerror or str(exc)


def size_text(n: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} bytes"


def open_regular(path, what: str = "file", error: type[ReuseError] = InputError):
    """A binary file object of `path`, which must be a regular file (never blocks on a FIFO)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({why(exc)})") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise error(f"{path}: {what} is {kind_of(mode)}, expected a regular file")
        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_bytes(path, limit: int, what: str = "file", error: type[ReuseError] = InputError) -> bytes:
    """The whole of a regular file of at most `limit` bytes."""
    with open_regular(path, what, error) as fh:
        try:
            data = fh.read(limit + 1)  # not the size fstat gives: /proc and the like report 0
        except OSError as exc:
            raise error(f"{path}: cannot read {what} ({why(exc)})") from None
    if len(data) > limit:
        raise error(f"{path}: {what} is larger than {size_text(limit)}, expected at most {size_text(limit)}")
    return data


def read_text(path, limit: int, what: str = "file", error: type[ReuseError] = InputError) -> str:
    data = read_bytes(path, limit, what, error)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: {what} is not UTF-8 text (byte {exc.start})") from None


def check_input(path, what: str = "file", error: type[ReuseError] = InputError) -> None:
    open_regular(path, what, error).close()


def check_output(path, what: str = "the output", error: type[ReuseError] = OutputError) -> None:
    """`path` may be written by an atomic rename: absent or a regular file, with a UTF-8 name."""
    try:
        os.fsencode(path).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{os.fsencode(path).decode('utf-8', 'backslashreplace')}: {what}'s name is not valid UTF-8 (byte {exc.start}), expected a "
                    f"UTF-8 file name") from None
    try:
        mode = os.lstat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return  # a new file; creating it names any problem with its folder
    except OSError as exc:
        raise error(f"{path}: cannot use it as {what} ({why(exc)})") from None
    if stat.S_ISDIR(mode):
        raise error(f"{path}: is a folder, expected a file path to write")
    if not stat.S_ISREG(mode):
        raise error(f"{path}: {what} is {kind_of(mode)}, expected a new path or a regular file (writing would "
                    f"replace it)")


def machine_memory() -> int:
    """Bytes of memory this process may use: the physical memory, or less under a cgroup limit."""
    total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    for limit in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(limit).read_text().strip()
        except OSError:
            continue
        if text.isdigit():
            total = min(total, int(text))
    return total


def check_memory(need: float, what: str, error: type[ReuseError] = InputError) -> None:
    """Refuse `what` (e.g. "--n-goals 100000000") when it needs more memory than the machine has."""
    have = machine_memory()
    if need > have:
        raise error(f"{what} needs ~{size_text(need)} of memory, more than the {size_text(have)} this machine has")
