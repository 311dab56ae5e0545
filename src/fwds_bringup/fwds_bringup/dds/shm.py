"""Fast DDS's shared-memory files that dead processes left in ``/dev/shm``: found and removed.

Fast DDS's SHM transport (the loopback profile's first transport) gives each participant
segments (``fastrtps_<16 hex>``) and ports (``fastrtps_port<N>``, with a named mutex
``sem.fastrtps_port<N>_mutex``). Beside each its owner keeps a lock file, ``_el`` (or ``_sl``
for a port several processes share), on which it holds an ``flock`` as long as it lives: the
kernel drops the lock when the process dies, however it dies. A lock file on which an
exclusive ``flock`` can be taken at once therefore belongs to processes that are all gone, and
its files can go: this is Fast DDS's own test of a zombie segment (``fastdds shm clean``
makes the same one). A process killed with SIGKILL leaves its files so; the run removes them
once its children have stopped (:meth:`fwds_bringup.dds.processes.Children.stop`).

Only ``flock`` tells: POSIX record locks (``lockf``) do not see an ``flock``, and a lock held
by a live process in another PID namespace sharing this ``/dev/shm`` still holds.

One kind of leftover has no lock file: a port whose owner closed it (removing its lock) while a
writer still had it open, the writer then killed. Nothing tells whose it is, so a run removes
such a port only if it is one of its own domain's (or of the range Fast DDS takes a port from
for each process, 7000-7399), was written since the run started, and no process maps it.
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

SHM = Path("/dev/shm")
"""Where POSIX shared memory and named semaphores live on Linux."""

_LOCK = re.compile(r"^(?P<base>fastrtps_(?:[0-9a-f]{16}|port\d{1,5}))_(?:el|sl)$")
_PORT = re.compile(r"^fastrtps_port(?P<number>\d{1,5})$")

PROCESS_PORTS = range(7000, 7400)
"""Fast DDS's ports below the first domain's (port base 7400 minus 400): one per process."""


def domain_ports(domain_id: int) -> range:
    """The ports of ROS domain ``domain_id`` (port base 7400, domain gain 250)."""
    return range(7400 + 250 * domain_id, 7400 + 250 * (domain_id + 1))


@dataclass(frozen=True)
class Leftover:
    """One dead segment or port: its lock file and the files that go with it."""

    lock: Path
    files: tuple[Path, ...]


def _held(lock: Path) -> bool:
    """Whether some process holds an ``flock`` on ``lock`` (a file we may not open counts as
    held: we cannot tell)."""
    try:
        fd = os.open(lock, os.O_RDONLY | os.O_CLOEXEC)
    except FileNotFoundError:
        return False
    except PermissionError:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as error:
        if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
            return True
        raise
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    finally:
        os.close(fd)


def leftovers(shm: Path = SHM) -> list[Leftover]:
    """Every segment and port in ``shm`` whose owners are all gone, by name."""
    try:
        names = sorted(os.listdir(shm))
    except OSError:
        return []
    found = []
    for name in names:
        match = _LOCK.match(name)
        if match is None:
            continue
        base = match["base"]
        companions = [base, f"sem.{base}_mutex"] if "port" in base else [base]
        if not _held(shm / name):
            found.append(Leftover(shm / name, tuple(shm / f for f in companions)))
    return found


def _mapped(shm: Path) -> set[str]:
    """The names of the files in ``shm`` that a process we can see has mapped."""
    names: set[str] = set()
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/maps", encoding="utf-8", errors="replace") as maps:
                for line in maps:
                    _, found, rest = line.partition(f"{shm}/")
                    if found:
                        names.add(rest.split()[0])
        except OSError:  # gone, or not ours to read
            continue
    return names


def unlocked_ports(domain_ids: Collection[int], since: float, shm: Path = SHM
                   ) -> list[Leftover]:
    """The ports in ``shm`` without a lock file of the domains ``domain_ids`` (or of
    :data:`PROCESS_PORTS`), written since ``since`` (s, epoch), that no process maps."""
    try:
        names = set(os.listdir(shm))
    except OSError:
        return []
    numbers = {port for domain_id in domain_ids for port in domain_ports(domain_id)}
    numbers.update(PROCESS_PORTS)
    ours = [name for name in sorted(names)
            if (match := _PORT.match(name)) is not None
            and not {f"{name}_el", f"{name}_sl"} & names
            and int(match["number"]) in numbers
            and _written_since(shm / name, since)]
    if not ours:
        return []
    mapped = _mapped(shm)
    return [Leftover(shm / name, (shm / f"sem.{name}_mutex",)) for name in ours
            if name not in mapped]


def _written_since(path: Path, since: float) -> bool:
    try:
        return path.stat().st_mtime >= since
    except OSError:
        return False


def remove_leftovers(shm: Path = SHM, *, domain_id: int | None = None,
                     since: float | None = None) -> list[Path]:
    """Remove the files of every dead segment and port in ``shm`` (a lock taken again in the
    meantime, by a process starting now, keeps its files), and given the run's ``domain_id``
    and start time ``since`` (s, epoch), its :func:`unlocked_ports`; the files removed."""
    removed = []
    unlocked = ([] if domain_id is None or since is None
                else unlocked_ports((domain_id,), since, shm))
    for leftover in leftovers(shm) + unlocked:
        if leftover.lock.name.endswith(("_el", "_sl")) and _held(leftover.lock):
            continue
        for path in (*leftover.files, leftover.lock):  # the lock last: it names the group
            try:
                path.unlink()
            except FileNotFoundError:
                continue
            except PermissionError:  # another user's: theirs to remove
                break
            removed.append(path)
    return removed
