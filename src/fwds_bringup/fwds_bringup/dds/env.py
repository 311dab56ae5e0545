"""The environment of every process of a run that starts DDS: confined to loopback, or to the
run's own hosts.

docs/dds_stack.md ("This ROS 2"): ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone sends
nothing off the host and fails safe; the Fast DDS profile (UDPv4 whitelisted to 127.0.0.1 plus
SHM, no builtin transports, unicast discovery on 127.0.0.1) is the second fence. Each run gets
its own ``ROS_DOMAIN_ID``. :func:`check_confined` refuses an environment that would let DDS
leave loopback; the orchestrator calls it on the children's environment, which is also its own,
before any process starts DDS.

A run with ``--hosts per-robot`` runs each process in a network namespace of the run's
(:mod:`fwds_bringup.dds.hosts`), which has no way out; there the range is ``SUBNET`` (LOCALHOST
would bind 127.0.0.1 only) and :func:`check_host_confined` refuses a profile that names any
address but the run's hosts' or that keeps shared memory (it would pass between hosts).
"""

from __future__ import annotations

import errno
import ipaddress
import os
import random
import socket
import xml.etree.ElementTree as ET
from collections.abc import Callable, Collection, Iterable, Mapping
from importlib import resources
from pathlib import Path

from fwds_kinematics.errors import ConfigError

DOMAIN_IDS = range(20, 101)
"""Where a free domain is looked for: below 101 a domain's ports stay under Linux's ephemeral
range (32768 and up), and 0..19 are left to other ROS 2 users of this machine."""
MAX_DOMAIN_ID = 232
"""Fast DDS's largest domain id (its port formula overflows 65535 beyond)."""

# Fast DDS's RTPS port formula (PB 7400, DG 250, PG 2; offsets d0 0, d1 10, d3 11).
_PORT_BASE, _DOMAIN_GAIN, _PARTICIPANT_GAIN = 7400, 250, 2
_DISCOVERY_MULTICAST, _DISCOVERY_UNICAST, _USER_UNICAST = 0, 10, 11

PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
"""The variable that names a process's Fast DDS profile."""
_SOURCE = "environment"
_MUST_BE_UNSET = {
    "ROS_STATIC_PEERS": "peers are contacted whatever the discovery range",
    "ROS_DISCOVERY_SERVER": "a discovery server may be on another host",
    "FASTDDS_ENVIRONMENT_FILE": "it can set a discovery server",
    "FASTDDS_BUILTIN_TRANSPORTS": "it replaces the profile's transports",
}


def loopback_profile() -> Path:
    """The shipped Fast DDS profile that keeps DDS on 127.0.0.1 (package data)."""
    return Path(str(resources.files("fwds_bringup") / "config" / "fastdds_loopback.xml"))


def discovery_ports(domain_id: int, participants: int) -> list[int]:
    """UDP ports Fast DDS binds for discovery and user traffic in ``domain_id`` for
    participant ids ``0 .. participants - 1``, plus the domain's discovery multicast port."""
    base = _PORT_BASE + _DOMAIN_GAIN * domain_id
    ports = [base + _DISCOVERY_MULTICAST]
    for participant in range(participants):
        ports += [base + _DISCOVERY_UNICAST + _PARTICIPANT_GAIN * participant,
                  base + _USER_UNICAST + _PARTICIPANT_GAIN * participant]
    return ports


def port_is_free(port: int) -> bool:
    """Whether a UDP socket can bind ``127.0.0.1:port`` now (nobody else uses it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError as error:
            if error.errno in (errno.EADDRINUSE, errno.EACCES):
                return False
            raise
    return True


def free_domain(participants: int, candidates: Iterable[int] | None = None,
                is_free: Callable[[int], bool] = port_is_free) -> int:
    """A domain id among ``candidates`` (default: :data:`DOMAIN_IDS` in random order) whose
    discovery ports for ``participants`` participants are all bindable on 127.0.0.1."""
    if candidates is None:
        shuffled = list(DOMAIN_IDS)
        random.shuffle(shuffled)
        candidates = shuffled
    tried = []
    for domain_id in candidates:
        if all(is_free(port) for port in discovery_ports(domain_id, participants)):
            return domain_id
        tried.append(domain_id)
    raise ConfigError(_SOURCE, "ROS_DOMAIN_ID", "a domain whose DDS ports on 127.0.0.1 are free "
                      "(pass --domain-id)", f"all busy: {tried}")


def given_domain(domain_id: int | None) -> int:
    """The domain a tool that joins a running formation uses (``fwds replay``, ``fwds
    param``): ``domain_id``, else ``ROS_DOMAIN_ID``, else ROS's 0."""
    if domain_id is not None:
        return domain_id
    text = os.environ.get("ROS_DOMAIN_ID", "").strip() or "0"
    if not text.isdigit() or int(text) > MAX_DOMAIN_ID:
        raise ConfigError("environment", "ROS_DOMAIN_ID", f"an integer 0..{MAX_DOMAIN_ID}",
                          text)
    return int(text)


def child_environment(base: Mapping[str, str], domain_id: int,
                      profile: Path | None = None) -> dict[str, str]:
    """``base`` (the caller's environment: keeps LD_LIBRARY_PATH, the ROS wheels' bootstrap
    marker, HOME, AMENT_PREFIX_PATH ...) with DDS confined to loopback in ``domain_id``."""
    env = dict(base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env[PROFILE_VARIABLE] = str(profile if profile is not None else loopback_profile())
    # A crashing child's last log lines must be in its log file, not in a lost buffer.
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _refuse(field: str, allowed: str, found: object) -> ConfigError:
    return ConfigError(_SOURCE, field, allowed, found)


def _is_loopback(address: str) -> bool:
    try:
        return ipaddress.ip_address(address.strip()).is_loopback
    except ValueError:
        return address.strip() == "localhost"


def host_environment(base: Mapping[str, str], profile: Path) -> dict[str, str]:
    """A host run's child environment (``base`` from :func:`child_environment`) for the host
    whose Fast DDS profile is ``profile``."""
    env = dict(base)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    env[PROFILE_VARIABLE] = str(profile)
    return env


def _check_profile(path_text: str | None, allowed: Callable[[str], bool] = _is_loopback,
                   where: str = "loopback") -> None:
    if not path_text:
        raise _refuse(PROFILE_VARIABLE, f"the path of a Fast DDS profile confined to {where}",
                      path_text)
    path = Path(path_text)
    # A wrong path makes Fast DDS silently fall back to its defaults (every interface).
    if not path.is_file():
        raise _refuse(PROFILE_VARIABLE, "an existing Fast DDS profile file", path_text)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise _refuse(PROFILE_VARIABLE, "a well-formed Fast DDS XML profile",
                      f"{path_text}: {error}") from error

    def elements(tag: str, under: ET.Element = root) -> list[ET.Element]:
        # By local name: the profile may or may not declare Fast DDS's XML namespace.
        return [e for e in under.iter() if e.tag.rpartition("}")[2] == tag]

    def texts(tag: str) -> list[str]:
        return [(e.text or "").strip() for e in elements(tag)]

    if texts("useBuiltinTransports") != ["false"]:
        raise _refuse(f"{PROFILE_VARIABLE} ({path_text})", "useBuiltinTransports false "
                      "(the builtin UDP transport binds every interface)",
                      texts("useBuiltinTransports"))
    whitelist = [(a.text or "") for w in elements("interfaceWhiteList")
                 for a in elements("address", w)]
    addresses = whitelist + texts("address")
    if not whitelist or not all(allowed(a) for a in addresses):
        raise _refuse(f"{PROFILE_VARIABLE} ({path_text})",
                      f"a UDP interface whitelist and locators on {where} only", addresses)
    if where != "loopback" and "SHM" in texts("type"):
        raise _refuse(f"{PROFILE_VARIABLE} ({path_text})", "no SHM transport (shared memory "
                      "passes between the hosts of one machine)", texts("type"))


def check_confined(env: Mapping[str, str]) -> None:
    """Refuse (:class:`ConfigError`) an environment that would not keep DDS on loopback, or
    that has no valid ``ROS_DOMAIN_ID`` of its own."""
    _check_range(env, "LOCALHOST")
    _check_rest(env)
    _check_profile(env.get(PROFILE_VARIABLE))
    _check_domain(env)


def check_host_confined(env: Mapping[str, str], addresses: Collection[str]) -> None:
    """Refuse (:class:`ConfigError`) a host run's environment whose DDS could talk to any
    address but ``addresses`` (the run's hosts'), or that has no valid ``ROS_DOMAIN_ID``."""
    _check_range(env, "SUBNET")
    _check_rest(env)
    _check_profile(env.get(PROFILE_VARIABLE), lambda a: a.strip() in addresses,
                   "the run's hosts (" + ", ".join(sorted(addresses)) + ")")
    _check_domain(env)


def _check_range(env: Mapping[str, str], expected: str) -> None:
    if env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != expected:
        raise _refuse("ROS_AUTOMATIC_DISCOVERY_RANGE", expected,
                      env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"))


def _check_rest(env: Mapping[str, str]) -> None:
    for name, why in _MUST_BE_UNSET.items():
        if env.get(name, "").strip():
            raise _refuse(name, f"unset ({why})", env[name])
    rmw = env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if rmw != "rmw_fastrtps_cpp":
        raise _refuse("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp (the loopback profile is Fast "
                      "DDS's)", rmw)
    newer = env.get("FASTDDS_DEFAULT_PROFILES_FILE")
    if newer and newer != env.get(PROFILE_VARIABLE):
        raise _refuse("FASTDDS_DEFAULT_PROFILES_FILE",
                      f"unset or {env.get(PROFILE_VARIABLE)}", newer)


def _check_domain(env: Mapping[str, str]) -> None:
    domain = env.get("ROS_DOMAIN_ID", "")
    if not domain.isdigit() or int(domain) > MAX_DOMAIN_ID:
        raise _refuse("ROS_DOMAIN_ID", f"an integer 0..{MAX_DOMAIN_ID}", domain)
