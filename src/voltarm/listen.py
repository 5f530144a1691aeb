"""Which addresses voltarm's servers listen on: this machine only, unless asked in so many words.

voltarm starts servers of its own: meshcat's (``voltarm play``, ``voltarm run --live``: a web
page and a ZeroMQ command socket) and a local Dask cluster (``voltarm sweep`` and ``voltarm
tune``: a scheduler, its workers and their nannies). They all listen on the loopback address
(127.0.0.1), with no Dask dashboard, and meshcat's command socket is on loopback always.

The one opening is meshcat's web page, on ``--host`` (:func:`check_host`):

- a loopback address (``127.0.0.1``, the default, ``localhost``, ``::1``): this machine only;
- an address of one of this machine's interfaces (``192.168.1.20``): open to that network,
  with a one-line warning;
- every interface only by its exact literal, ``0.0.0.0`` (IPv4) or ``::`` (IPv6), with the
  same warning. Other spellings of "every interface" (``0``, an empty string, ``[::]``,
  ``::0``, ``0:0::0``, ``::ffff:0.0.0.0``) and host names (which may resolve to anything) are
  refused: a wildcard is never opened by accident.
"""

from __future__ import annotations

import ipaddress
import socket
from dataclasses import dataclass

from voltarm.errors import ConfigError

#: The address voltarm's servers listen on unless told otherwise.
LOOPBACK = "127.0.0.1"
#: The literals that open meshcat's page on every interface.
WILDCARDS = ("0.0.0.0", "::")


@dataclass(frozen=True)
class Host:
    """Where a server listens and how its address is shown.

    Attributes:
        bind: The address to listen on.
        shown: The address to put in the URL printed for the user (loopback for a wildcard).
        warning: What to tell the user when the server is open to the network (else "").
    """

    bind: str
    shown: str
    warning: str = ""


def check_host(host: str, what: str = "--host") -> Host:
    """Check the address meshcat's web page is to listen on (rules in the module docstring).

    Raises:
        ConfigError: For a host name, a non-address, or a wildcard not spelled ``0.0.0.0`` or
            ``::``.
    """
    text = str(host).strip()
    if text.lower() == "localhost":
        return Host("localhost", "localhost")
    if _c_wildcard(text):
        raise ConfigError(
            f"{what} {host!r} means every network interface; to open meshcat's page to the "
            "network deliberately write it as 0.0.0.0 (IPv4) or :: (IPv6)"
        )
    try:
        address = ipaddress.ip_address(text[1:-1] if text.startswith("[") else text)
    except ValueError:
        raise ConfigError(
            f"{what} {host!r} is not an IP address: give 127.0.0.1 (this machine only, the "
            "default), an address of one of this machine's interfaces, or 0.0.0.0 or :: to "
            "open the page on every interface"
        ) from None
    mapped = getattr(address, "ipv4_mapped", None)
    plain = mapped if mapped is not None else address
    if plain.is_loopback:
        return Host(text.strip("[]"), _url_host(str(address)))
    if plain.is_unspecified:
        if text not in WILDCARDS:
            raise ConfigError(
                f"{what} {host!r} means every network interface; to open meshcat's page to the "
                "network deliberately write it as 0.0.0.0 (IPv4) or :: (IPv6)"
            )
        return Host(text, LOOPBACK, _warning(f"every network interface ({text})"))
    return Host(str(address), _url_host(str(address)), _warning(str(address)))


def _c_wildcard(text: str) -> bool:
    """Whether the C library reads ``text`` as every interface (``""``, ``0``, ``0x0``,
    ``0.0``, ``000.0.0.0``, ...), though it is not the literal ``0.0.0.0``."""
    if text == "":
        return True
    if text in WILDCARDS:
        return False
    try:
        return socket.inet_aton(text) == b"\0\0\0\0"
    except OSError:
        return False


def _url_host(address: str) -> str:
    return f"[{address}]" if ":" in address else address


def _warning(where: str) -> str:
    return (
        f"meshcat's page listens on {where}: anyone who can reach this machine there can watch "
        "the arm (its command socket stays on 127.0.0.1)"
    )


def announce_host(host: str) -> Host:
    """:func:`check_host`, and its warning printed on stderr in one line when there is one."""
    import sys

    spec = check_host(host)
    if spec.warning:
        print(f"voltarm: warning: {spec.warning}", file=sys.stderr, flush=True)
    return spec
