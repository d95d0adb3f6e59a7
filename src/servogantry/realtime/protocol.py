"""The UDP wire format between a control loop and (virtual) hardware, version 2.

Every datagram is one packet, little-endian, fixed size, and starts with a
4-byte header ``magic (2 bytes "SG"), version (u8), type (u8)``. A receiver
drops a datagram of the wrong size, magic, version or type.

========  =========  ======  ====================================================
type      direction  bytes   body after the header
========  =========  ======  ====================================================
HELLO     loop -> hw 12      ``seq`` u64 (0): start a session, send position
                             packets to my address
COMMAND   loop -> hw 32      ``seq`` u64, ``t_send`` f64 [s], ``u`` f64 [V],
                             ``flags`` u32 (bit 0 ENABLE: amplifier on, bit
                             1 LOCKSTEP)
POSITION  hw -> loop 40      ``seq`` u64, ``t_sample`` f64 [s], ``position`` f64
                             [m], ``u_applied`` f64 [V], ``flags`` u32 (bit 0
                             ENABLED, bit 1 LOCKSTEP)
BYE       loop -> hw 12      ``seq`` u64 (0): end my session, stop sending to me
REFUSE    hw -> loop 204     ``code`` u32, ``version`` u32 (the version the
                             hardware speaks), ``message`` 192 bytes UTF-8,
                             NUL-padded: why the hardware will not serve you
========  =========  ======  ====================================================

Sessions (new in version 2). The hardware serves one client at a time. A
HELLO from a new address while no session is active starts a session: the
hardware resets its state (a simulated stage: its initial state, its clock
at zero, its faults' clock not started, ``seq`` of its position packets
from 0) and sends position packets to that address. A HELLO or COMMAND from
another address while a session is active (the client was heard from
within the hardware's session timeout) is answered with REFUSE
(``REFUSE_BUSY``); a session ends on BYE, or when its client has been silent
for longer than the session timeout (the next client then takes over). A
packet with the right magic but another version is answered with REFUSE
(``REFUSE_VERSION``) in this version, and a client that receives a packet of
another version names both versions (:func:`peek_version`).

``seq`` counts the sender's packets of that type from 0, so a receiver can
spot loss (gaps), duplicates and reordering (``seq`` not above the last one).
``t_sample`` is the hardware's clock when the position was latched (only
differences and order matter: it need not agree with the loop's clock);
``t_send`` is the loop's clock when the command left. ``u_applied`` is the
command the amplifier actually applies (0 while disabled). A position packet
is sent at the hardware's sample rate to the session's client; a command
takes effect on arrival and is held until the next one (zero-order hold).
Commands with ENABLE clear switch the amplifier off.

Lockstep (flag bit 1, added to version 2). Hardware in lockstep (a
simulated stage: ``servogantry virtual-hw --lockstep``) has no sample clock
of its own: it advances one sample per command. It sets ``FLAG_LOCKSTEP``
in every position packet; position ``seq`` k is the sample latched at the
instant ``t_sample = k T`` (``T`` the period). A session's first position
(``seq`` 0, the initial state) answers the HELLO; a COMMAND with
``FLAG_LOCKSTEP`` and ``seq`` k (the sample it was computed from) is applied
at ``k T``, held for one period, and answered by position k + 1 latched at
``(k + 1) T``. A repeated command ``seq`` k (its answer was lost) is answered
by the same position again, without advancing; any other ``seq`` is counted
out of order and ignored. The loop's side (``--lockstep`` of the runner)
checks the flag in the first position packet and refuses hardware that is
not in lockstep, or is when the loop is not. Hardware in lockstep answers a
COMMAND without ``FLAG_LOCKSTEP`` with REFUSE (``REFUSE_MODE``), and
hardware on its own clock does the same for a COMMAND with it: a version-2
peer that does not know the flag (it ignores bit 1) meets a REFUSE with the
reason rather than a loop on stale samples.

Version history: 1, no sessions (the hardware kept its state from one client
to the next and served whichever address sent last); 2, sessions with a
reset, REFUSE; then (still version 2) the LOCKSTEP flag and ``REFUSE_MODE``.
"""

from __future__ import annotations

import struct

MAGIC = b"SG"
VERSION = 2

HELLO = 1
COMMAND = 2
POSITION = 3
BYE = 4
REFUSE = 5

#: REFUSE ``code``: another client holds the session.
REFUSE_BUSY = 1
#: REFUSE ``code``: the packet was of another protocol version.
REFUSE_VERSION = 2
#: REFUSE ``code``: lockstep and free-running (``FLAG_LOCKSTEP``) do not match.
REFUSE_MODE = 3
#: Bytes of the REFUSE message field.
REFUSE_MESSAGE_BYTES = 192

#: ``flags`` bit 0: amplifier enabled (POSITION) / enable requested (COMMAND).
FLAG_ENABLED = 1
#: ``flags`` bit 1: the hardware advances one sample per command (POSITION) /
#: this command is the one of position ``seq`` (COMMAND); see Lockstep above.
FLAG_LOCKSTEP = 2

HEADER = struct.Struct("<2sBB")
HELLO_PACKET = struct.Struct("<2sBBQ")
COMMAND_PACKET = struct.Struct("<2sBBQddI")
POSITION_PACKET = struct.Struct("<2sBBQdddI")
REFUSE_PACKET = struct.Struct(f"<2sBBII{REFUSE_MESSAGE_BYTES}s")
_BY_TYPE = {HELLO: HELLO_PACKET, COMMAND: COMMAND_PACKET, POSITION: POSITION_PACKET,
            BYE: HELLO_PACKET, REFUSE: REFUSE_PACKET}  # fmt: skip


class ProtocolError(ValueError):
    """A datagram that is not a valid packet of this protocol version."""


def encode_hello(kind: int = HELLO) -> bytes:
    """A HELLO (or, with ``kind=BYE``, a BYE) packet.

    Parameters
    ----------
    kind : int
        ``HELLO`` or ``BYE``.
    """
    return HELLO_PACKET.pack(MAGIC, VERSION, kind, 0)


def encode_command(seq: int, t_send: float, u: float, flags: int) -> bytes:
    """A COMMAND packet.

    Parameters
    ----------
    seq : int
        Command sequence number (>= 0).
    t_send : float
        Loop clock when sent [s].
    u : float
        Command [V].
    flags : int
        ``FLAG_ENABLED`` to have the amplifier on; ``FLAG_LOCKSTEP`` in lockstep
        (``seq`` is then the index of the position the command answers).
    """
    return COMMAND_PACKET.pack(MAGIC, VERSION, COMMAND, seq, t_send, u, flags)


def encode_position(seq: int, t_sample: float, position: float, u_applied: float,
                    flags: int) -> bytes:  # fmt: skip
    """A POSITION packet.

    Parameters
    ----------
    seq : int
        Position sequence number (>= 0).
    t_sample : float
        Hardware clock when the position was latched [s].
    position : float
        Measured position [m] (may be NaN: a faulty sensor).
    u_applied : float
        Command the amplifier applies [V].
    flags : int
        ``FLAG_ENABLED`` while the amplifier is on; ``FLAG_LOCKSTEP`` from
        hardware in lockstep.
    """
    return POSITION_PACKET.pack(MAGIC, VERSION, POSITION, seq, t_sample, position, u_applied,
                                flags)  # fmt: skip


def encode_refuse(code: int, message: str) -> bytes:
    """A REFUSE packet (the message is cut to 192 bytes of UTF-8).

    Parameters
    ----------
    code : int
        ``REFUSE_BUSY``, ``REFUSE_VERSION`` or ``REFUSE_MODE``.
    message : str
        Why, in one line.
    """
    text = message.encode("utf-8")[:REFUSE_MESSAGE_BYTES]
    return REFUSE_PACKET.pack(MAGIC, VERSION, REFUSE, code, VERSION, text)


def refuse_message(raw: bytes) -> str:
    """The text of a REFUSE packet's message field (NUL padding removed).

    Parameters
    ----------
    raw : bytes
        The ``message`` field as :func:`decode` returns it.
    """
    return raw.rstrip(b"\0").decode("utf-8", errors="replace")


def peek_version(data: bytes | bytearray | memoryview) -> int | None:
    """The version byte of a datagram that carries this protocol's magic (else None).

    Parameters
    ----------
    data : bytes-like
        One datagram.
    """
    if len(data) < HEADER.size or bytes(data[:2]) != MAGIC:
        return None
    return data[2]


def decode(data: bytes | bytearray | memoryview) -> tuple:
    """Check and unpack one packet.

    Parameters
    ----------
    data : bytes-like
        One datagram.

    Returns
    -------
    tuple
        ``(type, seq, ...)``: the packet's fields after magic and version
        (``HELLO``/``BYE``: ``(type, seq)``; ``COMMAND``: ``(type, seq,
        t_send, u, flags)``; ``POSITION``: ``(type, seq, t_sample, position,
        u_applied, flags)``; ``REFUSE``: ``(type, code, version, message)``,
        ``message`` raw bytes, see :func:`refuse_message`).

    Raises
    ------
    ProtocolError
        Wrong size, magic, version or type.
    """
    if len(data) < HEADER.size:
        raise ProtocolError(f"packet of {len(data)} bytes: shorter than the 4-byte header")
    magic, version, kind = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise ProtocolError(f"bad magic {magic!r} (expected {MAGIC!r})")
    if version != VERSION:
        raise ProtocolError(f"protocol version {version}: this side speaks version {VERSION}")
    layout = _BY_TYPE.get(kind)
    if layout is None:
        raise ProtocolError(f"unknown packet type {kind}")
    if len(data) != layout.size:
        raise ProtocolError(f"packet type {kind}: {len(data)} bytes, expected {layout.size}")
    return layout.unpack_from(data)[2:]
