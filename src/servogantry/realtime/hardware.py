"""The hardware interface the real-time loop drives, and its UDP implementation.

To run a controller on your own DAQ or drive, subclass
:class:`HardwareInterface` and implement ``read_position`` (non-blocking: the
newest position sample and when it was latched), ``write_command``
(non-blocking: the command in volts, held until the next), ``enable`` and
``disable`` (amplifier power); optionally ``open``/``close``, ``clock`` (the
loop's time base; default ``time.perf_counter``) and ``await_packet`` (a
blocking wait for a loop clocked by the samples). Every method is called
from the loop thread only and must return in a small fraction of the period.
:class:`UdpHardware` implements the protocol of
:mod:`servogantry.realtime.protocol` (``servogantry virtual-hw`` speaks it).
"""

from __future__ import annotations

import abc
import errno
import ipaddress
import math
import select
import socket
import struct
import time
from typing import NamedTuple
from urllib.parse import urlsplit

from servogantry.models.base import describe_value
from servogantry.realtime import protocol as wire

_SEQ = struct.Struct("<Q")
_POSITION_HEADER = wire.HEADER.pack(wire.MAGIC, wire.VERSION, wire.POSITION)


class HardwareError(RuntimeError):
    """The hardware cannot be reached or misbehaves."""


class Measurement(NamedTuple):
    """One position sample as the hardware reports it.

    Attributes
    ----------
    position : float
        Measured position [m] (NaN from a faulty sensor).
    sample_time : float
        When it was latched, in the hardware's clock [s]: a sample is new
        when this is later than any seen before.
    seq : int
        The hardware's sequence number of the report (-1: none yet).
    flags : int
        Hardware status bits (``protocol.FLAG_ENABLED``).
    applied : float
        The command the amplifier applies [V], if the hardware reports it
        (NaN if not).
    """

    position: float
    sample_time: float
    seq: int
    flags: int
    applied: float = math.nan


#: What :meth:`HardwareInterface.read_position` returns before any sample.
NO_MEASUREMENT = Measurement(math.nan, math.nan, -1, 0, math.nan)


class HardwareInterface(abc.ABC):
    """What the real-time loop needs from a stage: subclass this for your hardware.

    ``realtime`` is True for hardware in wall-clock time; a simulated stage
    sets it False and advances its model in :meth:`wait_until`.
    """

    realtime: bool = True

    def open(self) -> None:  # noqa: B027 - optional hook
        """Acquire the device (default: nothing)."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the device (default: nothing)."""

    @abc.abstractmethod
    def read_position(self) -> Measurement:
        """The newest position sample (non-blocking; repeats the last if none is new)."""

    @abc.abstractmethod
    def write_command(self, u: float) -> None:
        """Send the amplifier command [V] (non-blocking; held until the next).

        Parameters
        ----------
        u : float
            Command [V].
        """

    @abc.abstractmethod
    def enable(self) -> None:
        """Switch the amplifier on (the command starts at zero)."""

    @abc.abstractmethod
    def disable(self) -> None:
        """Switch the amplifier off (zero force)."""

    def clock(self) -> float:
        """The loop's time base [s] (default ``time.perf_counter``)."""
        return time.perf_counter()

    def wait_until(self, t: float, spin: float = 2e-4) -> None:
        """Return at time ``t`` on :meth:`clock`: sleep, then busy-wait the last ``spin``.

        Parameters
        ----------
        t : float
            Target time [s].
        spin : float
            Busy-wait margin [s] (the OS wakes a sleeper late by tens to hundreds of µs).
        """
        clock = self.clock
        remaining = t - clock()
        if remaining > spin:
            time.sleep(remaining - spin)
        while clock() < t:
            pass

    def await_packet(self, timeout: float) -> None:  # noqa: B027 - optional hook
        """Block until a new sample may be readable, at most ``timeout`` (a loop clocked by
        the samples polls :meth:`read_position` between calls). Default: return at once
        (busy polling); a driver with a blocking receive overrides it.

        Parameters
        ----------
        timeout : float
            Longest wait [s].
        """

    def stats(self) -> dict:
        """Counters for the run report (default: none)."""
        return {}

    def __enter__(self) -> HardwareInterface:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.disable()
        finally:
            self.close()


def parse_hw_url(url: str) -> tuple[str, int]:
    """``(host, port)`` of a ``udp://HOST:PORT`` hardware address.

    Parameters
    ----------
    url : str
        E.g. ``"udp://127.0.0.1:5555"``; any host name or address is accepted.

    Returns
    -------
    (str, int)

    Raises
    ------
    ValueError
        Not ``udp://``, no host, no port in 1-65535, a host that is not a
        valid name, an IPv6 address, the broadcast address 255.255.255.255 or
        a multicast address (the protocol is a session with one stage).
    """
    parts = urlsplit(url)
    if parts.scheme != "udp":
        raise ValueError(f"--hw {url!r}: the scheme must be udp:// (e.g. udp://127.0.0.1:5555)")
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname:
        raise ValueError(f"--hw {url!r}: no host (e.g. udp://127.0.0.1:5555)")
    if port is None or not 1 <= port <= 65535:
        raise ValueError(f"--hw {url!r}: give a port in 1-65535 (e.g. udp://127.0.0.1:5555)")
    if parts.path not in ("", "/") or parts.query or parts.fragment:
        raise ValueError(f"--hw {url!r}: only udp://HOST:PORT, no path or query")
    _check_host(url, parts.hostname)
    return parts.hostname, port


def _check_host(url: str, host: str) -> None:
    """Refuse a host the UDP client cannot hold a session with (ValueError naming ``--hw``)."""
    try:
        ip = ipaddress.ip_address(host)
    except ValueError:
        labels = host.rstrip(".").split(".")
        if len(host) > 253 or not all(0 < len(label) <= 63 for label in labels):
            rule = "at most 253 characters, dot-separated labels of 1-63"
            raise ValueError(f"--hw {describe_value(url)}: {describe_value(host, limit=80)} is "
                             f"not a valid host name ({rule})") from None  # fmt: skip
        return
    if ip.version == 6:
        raise ValueError(f"--hw {url!r}: IPv6 is not supported: give an IPv4 address or name")
    if ip == ipaddress.IPv4Address("255.255.255.255") or ip.is_multicast:
        kind = "the broadcast address" if ip.packed == b"\xff" * 4 else "a multicast address"
        raise ValueError(f"--hw {url!r}: {host} is {kind}: the protocol is a session with one "
                         "stage, give its own (unicast) address")  # fmt: skip


def connect_udp(host: str, port: int, url: str) -> socket.socket:
    """A non-blocking UDP socket connected to ``(host, port)``; nothing is sent.

    Parameters
    ----------
    host : str
        Host name or IPv4 address.
    port : int
        UDP port.
    url : str
        The ``--hw`` address, for messages.

    Raises
    ------
    HardwareError
        The host cannot be resolved, or the OS refuses the address (a
        broadcast address such as a subnet's ``x.x.x.255``, a firewall rule,
        no route); the message names ``--hw``.
    """
    try:
        infos = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
    except (OSError, UnicodeError) as err:  # socket.gaierror is an OSError
        raise HardwareError(f"--hw {url}: cannot resolve host {host!r} ({err})") from None
    address = infos[0][4]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.connect(address)
        sock.setblocking(False)
    except OSError as err:
        sock.close()
        why = f"cannot open a UDP socket to {address[0]} ({err.strerror or err})"
        if err.errno in (errno.EACCES, errno.EPERM):
            why = (f"the OS refuses to send to {address[0]} ({err.strerror}): a broadcast "
                   "address (255.255.255.255, or a subnet's such as x.x.x.255) or a firewall "
                   "rule; give the stage's own (unicast) address")  # fmt: skip
        raise HardwareError(f"--hw {url}: {why}") from None
    return sock


#: Why :meth:`UdpHardware.open` refuses hardware of the other mode, by the client's lockstep.
_MODES = {
    False: "{} is in lockstep (it advances one sample per command): run with --lockstep",
    True: "--lockstep: {} is not in lockstep (it samples on its own clock): start it with "
    "`servogantry virtual-hw --lockstep`",
}


class UdpHardware(HardwareInterface):
    """Hardware behind the UDP protocol of :mod:`servogantry.realtime.protocol`.

    Parameters
    ----------
    host : str
        Host name or address of the hardware.
    port : int
        Its UDP port.
    connect_timeout : float
        How long :meth:`open` waits for the first position packet [s]; > 0.
    """

    #: Whether this client runs in lockstep (:mod:`~servogantry.realtime.lockstep_hw`).
    lockstep = False

    def __init__(self, host: str, port: int, connect_timeout: float = 3.0) -> None:
        self.host = host
        self.port = int(port)
        self.connect_timeout = float(connect_timeout)
        self._sock: socket.socket | None = None
        self._rx = bytearray(2048)
        self._spare = bytearray(2048)
        self._flags = 0
        self._cmd_seq = 0
        self._last = NO_MEASUREMENT
        self._first_seq = -1
        self.received = 0
        self.stale_reads = 0
        self.out_of_order = 0
        self.malformed = 0
        self.send_errors = 0
        self.refusal: str | None = None  # the hardware's REFUSE message, if any

    @property
    def url(self) -> str:
        """``udp://host:port``."""
        return f"udp://{self.host}:{self.port}"

    def open(self) -> None:
        """Connect, say HELLO (start a session) and wait for the first position packet.

        Raises
        ------
        HardwareError
            The host cannot be resolved or the OS refuses to send to it
            (:func:`connect_udp`), the hardware refuses the session
            (another client holds it, or it speaks another protocol version:
            the message names both versions) or no position packet arrives
            within ``connect_timeout``, or the hardware is in lockstep
            (``protocol.FLAG_LOCKSTEP``) and this client not, or the reverse.
        """
        self._sock = connect_udp(self.host, self.port, self.url)
        deadline = time.perf_counter() + self.connect_timeout
        next_hello = 0.0
        while self._last.seq < 0:
            now = time.perf_counter()
            if now > deadline:
                self.close()
                raise HardwareError(
                    f"no position packet from {self.url} within {self.connect_timeout:g} s: "
                    f"is `servogantry virtual-hw --port {self.port}` (or your hardware) running?"
                )
            if now >= next_hello:
                self._send(wire.encode_hello())
                next_hello = now + 0.1
            time.sleep(0.005)
            self.read_position()
            if self.refusal is not None:
                message = self.refusal
                self.close()
                raise HardwareError(f"{self.url} refused the session: {message}")
        if bool(self._last.flags & wire.FLAG_LOCKSTEP) != self.lockstep:
            self.close()
            raise HardwareError(_MODES[self.lockstep].format(self.url))

    def _check_other(self, data: bytearray, n: int) -> None:
        """A datagram that is not a position packet: a refusal, another version, or junk."""
        self.malformed += 1
        version = wire.peek_version(memoryview(data)[:n])
        if version is not None and version != wire.VERSION:
            self.refusal = (f"it speaks protocol version {version}, this client speaks version "
                            f"{wire.VERSION}: update one side")  # fmt: skip
            return
        try:
            fields = wire.decode(memoryview(data)[:n])
        except wire.ProtocolError:
            return
        if fields[0] == wire.REFUSE:
            self.refusal = wire.refuse_message(fields[3])

    def _send(self, packet: bytes) -> None:
        try:
            self._sock.send(packet)
        except OSError:  # e.g. ICMP port unreachable from an earlier datagram
            self.send_errors += 1

    def read_position(self) -> Measurement:
        """Drain the socket; the newest position packet (by ``seq``) seen so far."""
        recv = self._sock.recv_into
        buf = self._rx
        size = wire.POSITION_PACKET.size
        seq_of = _SEQ.unpack_from
        best = self._last.seq
        got = None
        while True:
            try:
                n = recv(buf)
            except BlockingIOError:
                break
            except OSError:  # ICMP errors surface here on a connected socket
                self.send_errors += 1
                break
            if n != size or buf[:4] != _POSITION_HEADER:
                self._check_other(buf, n)
                continue
            seq = seq_of(buf, 4)[0]
            if seq <= best:
                self.out_of_order += 1
                continue
            best = seq
            self.received += 1
            # keep the newest packet's bytes, receive the next into the spare buffer
            got, buf = buf, (self._spare if buf is self._rx else self._rx)
        if got is None:
            self.stale_reads += 1
            return self._last
        _, _, _, seq, t_sample, y, applied, flags = wire.POSITION_PACKET.unpack_from(got)
        if self._first_seq < 0:
            self._first_seq = seq
        self._last = Measurement(y, t_sample, seq, flags, applied)
        return self._last

    def await_packet(self, timeout: float) -> None:
        """Block in ``select`` until the socket is readable.

        Parameters
        ----------
        timeout : float
            Longest wait [s].
        """
        select.select((self._sock,), (), (), max(timeout, 0.0))

    def _reset_counters(self) -> None:
        self.read_position()  # drain what queued up before
        self._first_seq = self._last.seq + 1
        self.received = self.stale_reads = self.out_of_order = self.malformed = 0
        self.send_errors = 0

    def write_command(self, u: float) -> None:
        """Send a COMMAND packet (with ENABLE while enabled).

        Parameters
        ----------
        u : float
            Command [V].
        """
        self._send(wire.encode_command(self._cmd_seq, time.perf_counter(), u, self._flags))
        self._cmd_seq += 1

    def enable(self) -> None:
        """Amplifier on, command zero; the packet counters start here."""
        self._reset_counters()
        self._flags = wire.FLAG_ENABLED
        self.write_command(0.0)

    def disable(self) -> None:
        """Amplifier off (sent three times: UDP may lose one)."""
        if self._sock is None:
            return
        self._flags = 0
        for _ in range(3):
            self.write_command(0.0)

    def close(self) -> None:
        """Say BYE and close the socket."""
        if self._sock is None:
            return
        self._send(wire.encode_hello(wire.BYE))
        self._sock.close()
        self._sock = None

    def stats(self) -> dict:
        """Packet counters since :meth:`enable`: received, lost (gaps in ``seq``), ..."""
        span = self._last.seq - self._first_seq + 1 if self._first_seq >= 0 else 0
        return {
            "packets_received": self.received,
            "packets_lost": max(0, span - self.received),
            "packets_out_of_order": self.out_of_order,
            "packets_malformed": self.malformed,
            "reads_without_new_packet": self.stale_reads,
            "send_errors": self.send_errors,
            "commands_sent": self._cmd_seq,
            "refusal": self.refusal,
        }
