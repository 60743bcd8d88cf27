"""Reaching a ``dask.distributed`` scheduler: the address checked, then a bounded handshake.

``dask.distributed.Client(address, timeout=...)`` bounds the TCP connect but
not the handshake after it: pointed at a port that accepts connections and
says nothing (the dashboard's 8787 instead of the scheduler's 8786, any web
server), it waits for ever.  A refused port is retried until the timeout.
So before any dask code runs, :func:`check_address` parses the address (a
one-line error for ``nonsense://x``, ``localhost`` without a port, ``::::``)
and :func:`identify` connects with a hard deadline and reads the greeting a
scheduler sends first on every new connection (a frame of msgpack naming
its ``compression``, ``python`` and ``pickle-protocol``): a refused port fails
at once, a silent or foreign one within :data:`IDENTIFY_SECONDS`.

:func:`local_cluster` starts a ``LocalCluster`` on this machine with every
server it opens on the loopback interface.

Only the standard library and linkage's own modules are imported here (dask
only inside :func:`local_cluster`).
"""

from __future__ import annotations

import re
import socket
import struct
import threading
import time

from ..errors import UsageError
from ..kinematics import heap

__all__ = ["check_address", "identify", "local_cluster", "IDENTIFY_SECONDS", "Address", "LOOPBACK"]

#: Where every server of a :func:`local_cluster` listens, on a port the system picks.
LOOPBACK = "127.0.0.1:0"

#: Hard deadline (s) to resolve, connect to and hear the greeting of a scheduler.
IDENTIFY_SECONDS = 1.5
#: Largest greeting read (bytes): a scheduler's is under 100.
_MAX_GREETING = 1 << 16

_ADDRESS = re.compile(r"(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?"
                      r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]{0,252}))"
                      r"(?::(?P<port>[0-9]{1,5}))?")


class Address(tuple):
    """``(host, port)`` of a scheduler; ``str()`` is its ``tcp://`` address."""

    @property
    def host(self) -> str:
        """The host name or address (IPv6 without brackets)."""
        return self[0]

    @property
    def port(self) -> int:
        """The TCP port."""
        return self[1]

    def __str__(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"tcp://{host}:{self.port}"


def _shown(address: str) -> str:
    return address if len(address) <= 80 else address[:80] + "..."


def check_address(address: str) -> Address:
    """The ``(host, port)`` of a ``--dask`` address ``tcp://HOST:PORT`` or ``HOST:PORT``.

    IPv6 hosts go in brackets (``tcp://[::1]:8786``).  Anything else is a
    one-line :class:`~linkage.errors.UsageError` naming the address; nothing
    is resolved or connected here.
    """
    text = str(address).strip()
    shown = _shown(str(address))
    m = _ADDRESS.fullmatch(text)
    if m is None:
        hint = "; IPv6 hosts go in brackets, e.g. tcp://[::1]:8786" if text.count(":") > 1 else ""
        raise UsageError(f"--dask {shown!r} is not a scheduler address tcp://HOST:PORT (or 'local'){hint}")
    scheme = (m.group("scheme") or "tcp").lower()
    if scheme != "tcp":
        raise UsageError(f"--dask {shown!r}: only tcp:// scheduler addresses are supported, not {scheme}://")
    if m.group("port") is None:
        raise UsageError(f"--dask {shown!r} has no port: write HOST:PORT (a scheduler listens on 8786 by default)")
    port = int(m.group("port"))
    if not 1 <= port <= 65535:
        raise UsageError(f"--dask {shown!r}: port must be 1 to 65535, not {port}")
    host = m.group("host").strip("[]")
    if ":" in host:
        try:
            socket.inet_pton(socket.AF_INET6, host)
        except OSError:
            raise UsageError(f"--dask {shown!r}: {host!r} is not an IPv6 address") from None
    return Address((host, port))


def _resolve(address: Address, seconds: float):
    """``getaddrinfo`` within ``seconds`` (it has no timeout of its own, so it runs in a daemon thread)."""
    out: dict = {}

    def work():
        try:
            out["infos"] = socket.getaddrinfo(address.host, address.port, type=socket.SOCK_STREAM)
        except OSError as exc:
            out["error"] = exc

    worker = threading.Thread(target=work, daemon=True, name="linkage-dask-resolve")
    worker.start()
    worker.join(max(seconds, 0.0))
    if "error" in out:
        raise UsageError(f"cannot reach the dask scheduler at {address}: cannot resolve {address.host!r} "
                         f"({getattr(out['error'], 'strerror', None) or out['error']})")
    if "infos" not in out:
        raise UsageError(f"cannot reach the dask scheduler at {address}: resolving {address.host!r} took more "
                         f"than {seconds:.1f} s")
    return out["infos"]


def _read_exactly(sock: socket.socket, n: int, deadline: float) -> bytes:
    data = b""
    while len(data) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise ConnectionResetError
        data += chunk
    return data


def _is_greeting(payload: bytes) -> bool:
    """Whether ``payload`` (after the 8-byte length) is a dask handshake: frame count, frame lengths, msgpack."""
    if len(payload) < 8:
        return False
    (count,) = struct.unpack_from("<Q", payload, 0)
    if not 1 <= count <= 16 or len(payload) < 8 * (1 + count):
        return False
    lengths = struct.unpack_from(f"<{count}Q", payload, 8)
    if sum(lengths) != len(payload) - 8 * (1 + count):
        return False
    first = payload[8 * (1 + count):8 * (1 + count) + lengths[0]]
    try:
        import msgpack
    except ImportError:  # pragma: no cover - distributed depends on msgpack
        return b"python" in first and b"compression" in first
    try:
        info = msgpack.unpackb(first, raw=False, strict_map_key=False)
    except Exception:  # any undecodable greeting is a foreign server
        return False
    return isinstance(info, dict) and "python" in info


def identify(address: Address, *, seconds: float = IDENTIFY_SECONDS) -> None:
    """Connect to ``address`` and hear a dask scheduler's greeting, all within ``seconds``.

    Raises a one-line :class:`~linkage.errors.UsageError`: refused (at once),
    unreachable, silent, or answering as something else (within ``seconds``).
    """
    deadline = time.monotonic() + seconds
    infos = _resolve(address, seconds)
    last: Exception | None = None
    for family, kind, proto, _, where in infos:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        sock = socket.socket(family, kind, proto)
        try:
            sock.settimeout(left)
            try:
                sock.connect(where)
            except ConnectionRefusedError as exc:
                last = exc
                continue
            except (TimeoutError, socket.timeout):
                raise UsageError(f"cannot reach the dask scheduler at {address}: no connection within "
                                 f"{seconds:g} s") from None
            except OSError as exc:
                last = exc
                continue
            try:
                (n,) = struct.unpack("<Q", _read_exactly(sock, 8, deadline))
                payload = _read_exactly(sock, n, deadline) if 16 <= n <= _MAX_GREETING else b""
            except (TimeoutError, socket.timeout):
                raise UsageError(f"{address} accepts connections but did not answer as a dask scheduler within "
                                 f"{seconds:g} s (a dashboard or web server? a scheduler listens on 8786 by "
                                 "default)") from None
            except OSError:
                payload = b""
            if not _is_greeting(payload):
                raise UsageError(f"{address} answered, but not as a dask scheduler (a dashboard or web server? "
                                 "a scheduler listens on 8786 by default)")
            return
        finally:
            sock.close()
    if isinstance(last, ConnectionRefusedError):
        raise UsageError(f"cannot reach the dask scheduler at {address}: connection refused "
                         "(no scheduler listens there)")
    reason = getattr(last, "strerror", None) or last or f"no connection within {seconds:g} s"
    raise UsageError(f"cannot reach the dask scheduler at {address}: {reason}")


def local_cluster(workers: int = 2, *, processes: bool = False):
    """A ``dask.distributed.LocalCluster`` of ``workers`` one-thread workers, every server on 127.0.0.1.

    ``LocalCluster(dashboard_address=None)`` turns the dashboard off but not
    the HTTP servers of its scheduler and workers: with thread workers
    (``inproc://`` transport, no host) they listen on every interface, the
    scheduler's on 8787 (a warning when that port is taken).  Here each
    listens on :data:`LOOPBACK`, a free port of the loopback interface.

    ``processes=True`` starts each worker in a process of its own (no
    shared interpreter lock: the cluster that pays on a long sweep).  dask's
    nanny starts them with ``MALLOC_TRIM_THRESHOLD_=65536``, which hands every
    freed temporary above 64 KiB back to the system and makes a worker 2-3x
    slower than this process on the same chunk; here they start with the C
    library's own heap, and with this process's tuning where this process
    has it (:func:`linkage.kinematics.heap.tuned`: the command line's).
    """
    import dask
    from dask.distributed import Client, LocalCluster

    options = dict(n_workers=int(workers), threads_per_worker=1, processes=processes, dashboard_address=None,
                   scheduler_kwargs={"dashboard_address": LOOPBACK}, worker_dashboard_address=LOOPBACK)
    if not processes:
        return LocalCluster(**options)
    environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
               if k != "MALLOC_TRIM_THRESHOLD_"}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
        cluster = LocalCluster(**options)
    if heap.tuned():
        with Client(cluster) as client:
            client.run(heap.keep_freed_memory)
    return cluster
