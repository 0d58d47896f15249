"""What a Dask cluster needs from us: the optional import, the scheduler
address checked before anything is written, one deadline to reach it, and
the cluster-wide limit on model calls in flight per endpoint.
"""

from __future__ import annotations

import ipaddress
import math
import os
import re

from ..errors import InputError, MMPError

# One deadline for reaching a running scheduler (--scheduler): the TCP connect,
# distributed's handshake and one identity call together. distributed's own
# timeout covers the connect alone, so a peer that accepted and never spoke
# held a run for good. MMP_DASK_CONNECT_TIMEOUT (seconds) changes it.
DASK_CONNECT_TIMEOUT_S = 30.0
CONNECT_TIMEOUT_ENV = "MMP_DASK_CONNECT_TIMEOUT"
SCHEDULER_FORM = "tcp://HOST:PORT or tls://HOST:PORT (HOST a name, an IPv4 address or [IPv6]; PORT 1..65535)"
_HOST_LABEL = re.compile(r"[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?")

DASK_MISSING = "--executor dask needs Dask: pip install 'mmp-astar[dask]' (or: pip install 'dask[distributed]')"


def import_distributed():
    """The distributed package, or InputError saying how to install the extra."""
    try:
        import distributed
    except ImportError:
        raise InputError(DASK_MISSING) from None
    return distributed


def check_scheduler_address(text: str, what: str = "--scheduler") -> str:
    """``text`` if it is tcp://HOST:PORT or tls://HOST:PORT, else InputError.
    Checked before anything is written: distributed took 40 s to turn
    "foo" or "tcp://[::1" into a traceback."""
    scheme, sep, rest = text.partition("://")
    host, port = "", ""
    if sep and scheme in ("tcp", "tls"):
        if rest.startswith("["):
            inside, bracket, after = rest[1:].partition("]")
            if bracket and after.startswith(":") and _ipv6(inside):
                host, port = inside, after[1:]
        else:
            name, _, port = rest.rpartition(":")
            host = name if _ipv4_or_name(name) else ""
    if not (host and port.isascii() and port.isdigit() and 1 <= int(port) <= 65535):
        raise InputError(f"{what} {text!r} is not {SCHEDULER_FORM}")
    return text


def _ipv6(text: str) -> bool:
    try:
        ipaddress.IPv6Address(text)
    except ValueError:
        return False
    return True


def _ipv4_or_name(text: str) -> bool:
    if re.fullmatch(r"[0-9.]+", text):  # all digits and dots: an IPv4 address or nothing
        try:
            ipaddress.IPv4Address(text)
        except ValueError:
            return False
        return True
    labels = text[:-1].split(".") if text.endswith(".") else text.split(".")
    return len(text) <= 253 and all(_HOST_LABEL.fullmatch(label) for label in labels)


def connect_timeout() -> float:
    """The deadline for reaching a scheduler: DASK_CONNECT_TIMEOUT_S, or
    $MMP_DASK_CONNECT_TIMEOUT seconds."""
    text = os.environ.get(CONNECT_TIMEOUT_ENV, "").strip()
    if not text:
        return DASK_CONNECT_TIMEOUT_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= 3600):
        raise InputError(f"${CONNECT_TIMEOUT_ENV} {text!r} must be seconds, > 0 and at most 3600")
    return value


def probe_scheduler(distributed, address: str, timeout_s: float) -> None:
    """MMPError unless a Dask scheduler answers at ``address`` within
    ``timeout_s`` seconds, all steps together. Whatever a peer that is no
    scheduler makes distributed raise (an SSH banner read as a frame length
    was a MemoryError for 2.82 EiB) becomes one line."""
    import asyncio

    from distributed.comm import CommClosedError, connect

    where = f"cannot reach the Dask scheduler {address}"
    no_answer = f"{where}: no answer within {timeout_s:g} s"
    connection_args = distributed.Security().get_connection_args("client")  # tls:// as Client would
    if address.startswith("tls://") and connection_args.get("ssl_context") is None:
        # Else distributed's complaint would read as a peer that is no scheduler.
        raise InputError(
            f"--scheduler {address}: tls:// needs Dask's client TLS settings "
            "(distributed.comm.tls.ca-file and .client.cert), and none are configured"
        )

    async def ask():
        # distributed retries a refused connect; it gives up (up to) a second
        # before the overall deadline so that its reason reaches the message.
        comm = await connect(address, timeout=timeout_s - min(1.0, timeout_s / 2), **connection_args)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        reply = asyncio.run(asyncio.wait_for(ask(), timeout_s))
    except asyncio.TimeoutError:
        raise MMPError(no_answer) from None
    except CommClosedError:  # the peer hung up mid-handshake
        raise MMPError(f"{where}: it did not answer as a Dask scheduler") from None
    except OSError as exc:  # distributed retries a refused connect until the deadline
        cause: BaseException = exc
        while cause.__cause__ is not None:  # distributed wraps the socket's error twice
            cause = cause.__cause__
        # On a loaded machine distributed's last try may end cancelled, which hides
        # why the earlier ones failed: one plain connect says whether the port refuses.
        if isinstance(cause, ConnectionRefusedError) or _refuses(address):
            reason = "connection refused"
        else:
            reason = f"{cause.__class__.__name__}: {cause}".rstrip(": ")
        raise MMPError(f"{no_answer} ({reason})") from None
    except Exception:  # noqa: BLE001 - any failure of a peer's reply is the same one line
        raise MMPError(f"{where}: it did not answer as a Dask scheduler") from None
    if not (isinstance(reply, dict) and reply.get("type") == "Scheduler"):
        raise MMPError(f"{where}: it did not answer as a Dask scheduler")


def _refuses(address: str) -> bool:
    """True when a plain TCP connect to the scheduler address is refused."""
    import socket

    host, _, port = address.split("://", 1)[1].rpartition(":")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=1.0).close()
    except ConnectionRefusedError:
        return True
    except (OSError, ValueError):
        return False
    return False


def cluster_limiter(name: str, max_leases: int):
    """A cluster-wide bound on calls in flight to one endpoint: a named
    ``distributed.Semaphore`` (a context manager), for a ChatClient's limiter."""
    distributed = import_distributed()
    return distributed.Semaphore(max_leases=max_leases, name=name)
