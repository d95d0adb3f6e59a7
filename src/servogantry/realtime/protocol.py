"""The UDP wire format between a control loop and (virtual) hardware, versions 2 and 3.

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

Version 3: several axes (a gantry). Everything above holds, the header
carries version 3, and COMMAND and POSITION carry one value per axis:

========  =========  ======  ====================================================
type      direction  bytes   body after the header (version 3)
========  =========  ======  ====================================================
COMMAND   loop -> hw 44      ``seq`` u64, ``t_send`` f64 [s], ``flags`` u32,
                             ``n_axes`` u32, ``u`` 2 x f64 [V]
POSITION  hw -> loop 60      ``seq`` u64, ``t_sample`` f64 [s], ``flags`` u32,
                             ``n_axes`` u32, ``position`` 2 x f64 [m],
                             ``u_applied`` 2 x f64 [V]
========  =========  ======  ====================================================

The packets are fixed-size for :data:`MAX_AXES` axes, ``n_axes`` (1 to
:data:`MAX_AXES`) says how many are used (the entries past it are 0); all axes
are latched at the one ``t_sample`` and commanded by the one packet. HELLO,
BYE and REFUSE keep their version-2 bodies. A peer speaks one version: a
single-axis peer version 2, a gantry peer (``servogantry codegen --runner``
and ``virtual-hw --backend c`` of a two-axis scenario) version 3, so a
single-axis peer meets a gantry peer with ``REFUSE_VERSION`` naming both, and
a version-3 peer answers a COMMAND whose ``n_axes`` is not its own with
``REFUSE_AXES``.

Version history: 1, no sessions (the hardware kept its state from one client
to the next and served whichever address sent last); 2, sessions with a
reset, REFUSE; then (still version 2) the LOCKSTEP flag and ``REFUSE_MODE``;
3, the gantry: per-axis COMMAND and POSITION with ``n_axes``, ``REFUSE_AXES``
(version 2 stays the single-axis protocol).
"""

from __future__ import annotations

import struct

MAGIC = b"SG"
#: The single-axis protocol's version.
VERSION = 2
#: The version of the several-axis packets (a gantry).
VERSION_AXES = 3
#: Axes a version-3 COMMAND or POSITION has room for.
MAX_AXES = 2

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
#: REFUSE ``code``: the COMMAND's ``n_axes`` is not the hardware's (version 3).
REFUSE_AXES = 4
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
#: Version 3: ``seq, t_send, flags, n_axes, u[MAX_AXES]``.
COMMAND_AXES_PACKET = struct.Struct(f"<2sBBQdII{MAX_AXES}d")
#: Version 3: ``seq, t_sample, flags, n_axes, position[MAX_AXES], u_applied[MAX_AXES]``.
POSITION_AXES_PACKET = struct.Struct(f"<2sBBQdII{MAX_AXES}d{MAX_AXES}d")
_BY_TYPE = {HELLO: HELLO_PACKET, COMMAND: COMMAND_PACKET, POSITION: POSITION_PACKET,
            BYE: HELLO_PACKET, REFUSE: REFUSE_PACKET}  # fmt: skip
_BY_TYPE_AXES = {**_BY_TYPE, COMMAND: COMMAND_AXES_PACKET, POSITION: POSITION_AXES_PACKET}


class ProtocolError(ValueError):
    """A datagram that is not a valid packet of this protocol version."""


def encode_hello(kind: int = HELLO, version: int = VERSION) -> bytes:
    """A HELLO (or, with ``kind=BYE``, a BYE) packet.

    Parameters
    ----------
    kind : int
        ``HELLO`` or ``BYE``.
    version : int
        ``VERSION`` (2, one axis) or ``VERSION_AXES`` (3, a gantry).
    """
    return HELLO_PACKET.pack(MAGIC, version, kind, 0)


def _axes(name: str, values) -> tuple[int, list[float]]:
    """``(n_axes, values padded to MAX_AXES)``; ProtocolError outside 1-MAX_AXES values."""
    values = [float(v) for v in values]
    if not 1 <= len(values) <= MAX_AXES:
        raise ProtocolError(f"{name}: {len(values)} axes, must be 1-{MAX_AXES}")
    return len(values), values + [0.0] * (MAX_AXES - len(values))


def encode_command_axes(seq: int, t_send: float, u, flags: int) -> bytes:
    """A version-3 COMMAND packet (one command per axis).

    Parameters
    ----------
    seq : int
        Command sequence number (>= 0).
    t_send : float
        Loop clock when sent [s].
    u : sequence of float
        Command per axis [V] (1 to ``MAX_AXES`` of them).
    flags : int
        As :func:`encode_command`.
    """
    n, values = _axes("u", u)
    return COMMAND_AXES_PACKET.pack(MAGIC, VERSION_AXES, COMMAND, seq, t_send, flags, n, *values)


def encode_position_axes(seq: int, t_sample: float, position, u_applied, flags: int) -> bytes:
    """A version-3 POSITION packet (every axis latched at ``t_sample``).

    Parameters
    ----------
    seq : int
        Position sequence number (>= 0).
    t_sample : float
        Hardware clock when the positions were latched [s].
    position : sequence of float
        Measured position per axis [m].
    u_applied : sequence of float
        Command the amplifier applies per axis [V] (as many as ``position``).
    flags : int
        As :func:`encode_position`.
    """
    n, y = _axes("position", position)
    m, u = _axes("u_applied", u_applied)
    if m != n:
        raise ProtocolError(f"u_applied: {m} axes, position {n}")
    return POSITION_AXES_PACKET.pack(MAGIC, VERSION_AXES, POSITION, seq, t_sample, flags, n,
                                     *y, *u)  # fmt: skip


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


def encode_refuse(code: int, message: str, version: int = VERSION) -> bytes:
    """A REFUSE packet (the message is cut to 192 bytes of UTF-8).

    Parameters
    ----------
    code : int
        ``REFUSE_BUSY``, ``REFUSE_VERSION``, ``REFUSE_MODE`` or ``REFUSE_AXES``.
    message : str
        Why, in one line.
    version : int
        The version the sender speaks (header and ``version`` field).
    """
    text = message.encode("utf-8")[:REFUSE_MESSAGE_BYTES]
    return REFUSE_PACKET.pack(MAGIC, version, REFUSE, code, version, text)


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


def decode(data: bytes | bytearray | memoryview, version: int = VERSION) -> tuple:
    """Check and unpack one packet.

    Parameters
    ----------
    data : bytes-like
        One datagram.
    version : int
        The version this side speaks: ``VERSION`` (2) or ``VERSION_AXES`` (3,
        whose COMMAND is ``(type, seq, t_send, u, flags)`` and POSITION
        ``(type, seq, t_sample, position, u_applied, flags)`` with ``u``,
        ``position``, ``u_applied`` tuples of ``n_axes`` values).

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
    magic, got, kind = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise ProtocolError(f"bad magic {magic!r} (expected {MAGIC!r})")
    if got != version:
        raise ProtocolError(f"protocol version {got}: this side speaks version {version}")
    layout = (_BY_TYPE_AXES if version == VERSION_AXES else _BY_TYPE).get(kind)
    if layout is None:
        raise ProtocolError(f"unknown packet type {kind}")
    if len(data) != layout.size:
        raise ProtocolError(f"packet type {kind}: {len(data)} bytes, expected {layout.size}")
    fields = layout.unpack_from(data)[2:]
    if version != VERSION_AXES or kind not in (COMMAND, POSITION):
        return fields
    kind, seq, t, flags, n = fields[:5]
    if not 1 <= n <= MAX_AXES:
        raise ProtocolError(f"packet type {kind}: n_axes = {n}, must be 1-{MAX_AXES}")
    values = fields[5:]
    if kind == COMMAND:
        return (kind, seq, t, tuple(values[:n]), flags)
    return (kind, seq, t, tuple(values[:n]), tuple(values[MAX_AXES : MAX_AXES + n]), flags)
