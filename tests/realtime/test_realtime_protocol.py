"""Wire format, hardware addresses and fault specifications."""

from __future__ import annotations

import math

import pytest

from servogantry.models.base import ParameterError
from servogantry.realtime import protocol as wire
from servogantry.realtime.faults import (
    Fault,
    FaultInjector,
    FaultSchedule,
    format_fault,
    load_faults,
    parse_fault,
)
from servogantry.realtime.hardware import parse_hw_url


def test_packets_round_trip_with_fixed_sizes():
    assert wire.HELLO_PACKET.size == 12
    assert wire.COMMAND_PACKET.size == 32
    assert wire.POSITION_PACKET.size == 40
    assert wire.decode(wire.encode_hello()) == (wire.HELLO, 0)
    assert wire.decode(wire.encode_hello(wire.BYE)) == (wire.BYE, 0)
    assert wire.decode(wire.encode_command(7, 1.5, -2.25, wire.FLAG_ENABLED)) == (
        wire.COMMAND, 7, 1.5, -2.25, wire.FLAG_ENABLED)  # fmt: skip
    kind, seq, t_sample, y, u, flags = wire.decode(wire.encode_position(2**40, 3.0, math.nan,
                                                                        0.5, 0))  # fmt: skip
    assert (kind, seq, t_sample, u, flags) == (wire.POSITION, 2**40, 3.0, 0.5, 0)
    assert math.isnan(y)  # a NaN position travels as NaN


def test_version_3_packets_carry_each_axis():
    # the gantry's packets: fixed size for MAX_AXES = 2, n_axes of them used
    assert (wire.VERSION_AXES, wire.MAX_AXES) == (3, 2)
    assert wire.COMMAND_AXES_PACKET.size == 44 and wire.POSITION_AXES_PACKET.size == 60
    v3 = wire.VERSION_AXES
    both = wire.FLAG_ENABLED | wire.FLAG_LOCKSTEP
    command = wire.encode_command_axes(9, 0.25, (1.5, -2.0), both)
    assert command[2] == 3 and wire.decode(command, v3) == (wire.COMMAND, 9, 0.25, (1.5, -2.0),
                                                            both)  # fmt: skip
    position = wire.encode_position_axes(4, 1e-3, (2e-3, -1e-7), (0.5, 0.0), wire.FLAG_ENABLED)
    assert wire.decode(position, v3) == (wire.POSITION, 4, 1e-3, (2e-3, -1e-7), (0.5, 0.0),
                                         wire.FLAG_ENABLED)  # fmt: skip
    one = wire.encode_command_axes(1, 0.0, (3.0,), 0)  # one axis in a version-3 packet
    assert len(one) == 44 and wire.decode(one, v3)[3] == (3.0,)
    assert wire.decode(wire.encode_hello(wire.BYE, v3), v3) == (wire.BYE, 0)
    assert wire.decode(wire.encode_refuse(wire.REFUSE_AXES, "axes", v3), v3)[:3] == (
        wire.REFUSE, wire.REFUSE_AXES, 3)  # fmt: skip
    # each side speaks one version: version 2 and 3 packets do not mix
    with pytest.raises(wire.ProtocolError, match="version 3: this side speaks version 2"):
        wire.decode(command)
    with pytest.raises(wire.ProtocolError, match="version 2: this side speaks version 3"):
        wire.decode(wire.encode_command(0, 0.0, 1.0, 0), v3)
    with pytest.raises(wire.ProtocolError, match="u: 3 axes, must be 1-2"):
        wire.encode_command_axes(0, 0.0, (1.0, 2.0, 3.0), 0)
    bad = bytearray(command)
    bad[24:28] = (7).to_bytes(4, "little")
    with pytest.raises(wire.ProtocolError, match="n_axes = 7, must be 1-2"):
        wire.decode(bytes(bad), v3)


def test_the_lockstep_flag_and_refusal_code():
    # an added flag bit of version 2: distinct from ENABLE, both travel together
    assert wire.VERSION == 2
    assert wire.FLAG_LOCKSTEP & wire.FLAG_ENABLED == 0
    both = wire.FLAG_ENABLED | wire.FLAG_LOCKSTEP
    assert wire.decode(wire.encode_command(5, 0.0, 1.0, both))[-1] == both
    assert wire.decode(wire.encode_position(6, 6e-4, 1e-6, 1.0, both))[-1] == both
    assert len({wire.REFUSE_BUSY, wire.REFUSE_VERSION, wire.REFUSE_MODE}) == 3
    _, code, version, message = wire.decode(wire.encode_refuse(wire.REFUSE_MODE, "lockstep"))
    assert (code, version, wire.refuse_message(message)) == (wire.REFUSE_MODE, 2, "lockstep")


@pytest.mark.parametrize(
    ("data", "words"),
    [
        (b"SG", "shorter"),
        (b"XX" + bytes([1, 3]) + bytes(36), "magic"),
        (b"SG" + bytes([1, 3]) + bytes(36), "version 1"),
        (b"SG" + bytes([2, 9]) + bytes(36), "unknown packet type 9"),
        (wire.encode_position(1, 0.0, 0.0, 0.0, 0)[:-1], "39 bytes, expected 40"),
    ],
)
def test_bad_datagrams_are_rejected(data, words):
    with pytest.raises(wire.ProtocolError, match=words):
        wire.decode(data)


def test_hw_url():
    assert parse_hw_url("udp://127.0.0.1:5555") == ("127.0.0.1", 5555)
    assert parse_hw_url("udp://localhost:1/") == ("localhost", 1)
    # any host name is accepted (parsed only: the tests only ever connect to 127.0.0.1)
    for bad, words in [
        ("tcp://127.0.0.1:5555", "scheme must be udp"),
        ("127.0.0.1:5555", "scheme must be udp"),
        ("udp://:5555", "no host"),
        ("udp://127.0.0.1", "port in 1-65535"),
        ("udp://127.0.0.1:0", "port in 1-65535"),
        ("udp://127.0.0.1:99999", "port in 1-65535"),
        ("udp://127.0.0.1:5555/x", "no path"),
    ]:
        with pytest.raises(ValueError, match=words):
            parse_hw_url(bad)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("stale@5", Fault(kind="stale", start=5.0)),
        ("loss:0.3@2-4", Fault(kind="loss", start=2.0, end=4.0, probability=0.3)),
        ("delay:4e-3@2-3.5", Fault(kind="delay", start=2.0, end=3.5, delay=4e-3)),
        ("jump:-1e-4@5", Fault(kind="jump", start=5.0, offset=-1e-4)),
        ("nan@5e-1-5.01", Fault(kind="nan", start=0.5, end=5.01)),
        ("amplifier@0", Fault(kind="amplifier")),
    ],
)
def test_fault_syntax(text, expected):
    assert parse_fault(text) == expected
    assert parse_fault(format_fault(expected)) == expected


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("stale", "expected KIND"),
        ("melt@1", "'melt' is not one of"),
        ("nan:3@1", "takes no :VALUE"),
        ("loss:x@1", "'x' is not a number"),
        ("loss:1.5@1", "probability"),
        ("stale@3-2", "must be after start"),
    ],
)
def test_bad_fault_syntax_is_explained(text, words):
    with pytest.raises(ParameterError, match=words):
        parse_fault(text)


def test_fault_parameters_belong_to_their_kind():
    with pytest.raises(ParameterError, match="offset applies to kind jump"):
        Fault(kind="nan", offset=1e-3)


def test_fault_file(tmp_path):
    path = tmp_path / "faults.yaml"
    path.write_text(
        "seed: 3\nfaults:\n  - {kind: loss, start: 2.0, end: 4.0, probability: 0.25}\n"
        "  - {kind: jump, start: 5.0, offset: 1.0e-4}\n"
    )
    schedule = load_faults(path)
    assert schedule.seed == 3
    assert schedule.faults == (parse_fault("loss:0.25@2-4"), parse_fault("jump:1e-4@5"))
    assert schedule.describe() == "loss:0.25@2.0-4.0, jump:0.0001@5.0"
    path.write_text("faults:\n  - {kind: loss, probability: 2}\n")
    with pytest.raises(ParameterError, match=r"faults\[0\].*probability"):
        load_faults(path)
    path.write_text("- 1\n")
    with pytest.raises(ParameterError, match="top level must be a mapping"):
        load_faults(path)
    with pytest.raises(ParameterError, match="cannot read"):
        load_faults(tmp_path / "missing.yaml")


def test_injector_effects():
    inj = FaultInjector(FaultSchedule(faults=(
        parse_fault("jump:1e-3@1"), parse_fault("stale@2-3"), parse_fault("nan@4-5"),
        parse_fault("amplifier@6-7"), parse_fault("loss@8-9"), parse_fault("delay:0.01@10"),
    )))  # fmt: skip
    assert inj.sensor(0.5, 0.5, 1.0) == (0.5, 1.0)
    assert inj.sensor(1.5, 1.5, 1.0) == (1.5, 1.0 + 1e-3)  # offset while active
    frozen = inj.sensor(1.9, 1.9, 2.0)
    assert inj.sensor(2.5, 2.5, 7.0) == frozen  # dropout: the last report repeats
    assert inj.sensor(3.5, 3.5, 7.0) == (3.5, 7.0 + 1e-3)
    assert math.isnan(inj.sensor(4.5, 4.5, 7.0)[1])
    assert inj.applied_command(6.5, 3.0) == 0.0
    assert inj.applied_command(7.5, 3.0) == 3.0
    assert inj.position_latency(8.5) is None
    assert inj.command_lost(8.5)
    assert inj.position_latency(9.5) == 0.0
    assert inj.position_latency(10.5) == 0.01
