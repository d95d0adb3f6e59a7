"""``sg_wire.h``, the C of the UDP wire format shared by the runner and the C stage.

Its constants are those of the specification, ``servogantry.realtime.protocol``;
it compiles warning-free on its own (unused helpers included); its helpers pack
the very bytes the Python encoders do; both generators write it beside their C.
"""

from __future__ import annotations

import re
import subprocess

from servogantry.codegen import stage as c_stage
from servogantry.codegen.build import STRICT_FLAGS, run_compiler
from servogantry.codegen.runner import generator as runner_generator
from servogantry.codegen.wire import WIRE_HEADER, wire_header
from servogantry.realtime import protocol

_DEFINE = re.compile(r"^#define (SG_[A-Z0-9_]+) (\"[^\"]*\"|'.'|\d+u?)(?=\s)", re.MULTILINE)


def _defines() -> dict[str, object]:
    found = {}
    for name, value in _DEFINE.findall(wire_header()):
        if value.startswith(('"', "'")):
            found[name] = value[1:-1].encode("ascii")
        else:
            found[name] = int(value.rstrip("u"))
    return found


def test_the_header_constants_are_the_protocols():
    # tolerance: none, integers and bytes
    d = _defines()
    assert d["SG_MAGIC"] == protocol.MAGIC
    assert d["SG_MAGIC_0"] + d["SG_MAGIC_1"] == protocol.MAGIC
    assert d["SG_VERSION"] == protocol.VERSION
    for name in ("HELLO", "COMMAND", "POSITION", "BYE", "REFUSE"):
        assert d[f"SG_{name}"] == getattr(protocol, name), name
    assert d["SG_HEADER_BYTES"] == protocol.HEADER.size
    assert d["SG_HELLO_BYTES"] == protocol.HELLO_PACKET.size
    assert d["SG_COMMAND_BYTES"] == protocol.COMMAND_PACKET.size
    assert d["SG_POSITION_BYTES"] == protocol.POSITION_PACKET.size
    assert d["SG_REFUSE_BYTES"] == protocol.REFUSE_PACKET.size
    assert d["SG_REFUSE_MESSAGE_BYTES"] == protocol.REFUSE_MESSAGE_BYTES
    assert d["SG_FLAG_ENABLED"] == protocol.FLAG_ENABLED
    assert d["SG_REFUSE_BUSY"] == protocol.REFUSE_BUSY
    assert d["SG_REFUSE_VERSION"] == protocol.REFUSE_VERSION
    assert d["SG_FLAG_LOCKSTEP"] == protocol.FLAG_LOCKSTEP
    assert d["SG_REFUSE_MODE"] == protocol.REFUSE_MODE
    # version 3 (a gantry): the per-axis packets
    assert d["SG_VERSION_AXES"] == protocol.VERSION_AXES
    assert d["SG_MAX_AXES"] == protocol.MAX_AXES
    assert d["SG_COMMAND_AXES_BYTES"] == protocol.COMMAND_AXES_PACKET.size
    assert d["SG_POSITION_AXES_BYTES"] == protocol.POSITION_AXES_PACKET.size
    assert d["SG_REFUSE_AXES"] == protocol.REFUSE_AXES
    assert "servogantry.realtime.protocol" in wire_header()


_PACK = r"""
#include <stdio.h>
#include "sg_wire.h"

static void show(const unsigned char *b, size_t n)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        printf("%02x", b[i]);
    }
    printf("\n");
}

int main(void)
{
    unsigned char c[SG_COMMAND_BYTES], p[SG_POSITION_BYTES], h[SG_HELLO_BYTES];
    put_header(c, SG_COMMAND);
    put_u64(c + 4, 123456789012345ULL);
    put_f64(c + 12, 1.25);
    put_f64(c + 20, -3.5e-7);
    put_u32(c + 28, SG_FLAG_ENABLED);
    put_header(p, SG_POSITION);
    put_u64(p + 4, 7u);
    put_f64(p + 12, 0.001);
    put_f64(p + 20, -0.0625);
    put_f64(p + 28, 9.75);
    put_u32(p + 36, 0u);
    put_header(h, SG_BYE);
    put_u64(h + 4, 0u);
    show(c, sizeof c);
    show(p, sizeof p);
    show(h, sizeof h);
    printf("%d %llu %.17g %u\n", has_magic(c, (long)sizeof c),
           (unsigned long long)get_u64(c + 4), get_f64(c + 20), (unsigned)get_u32(c + 28));
    return 0;
}
"""


def test_the_header_builds_warning_free_with_no_helper_used(cc, tmp_path):
    (tmp_path / WIRE_HEADER).write_text(wire_header())
    src = tmp_path / "only_header.c"
    src.write_text('#include "sg_wire.h"\n\nint main(void)\n{\n    return SG_VERSION - 2;\n}\n')
    run_compiler([*STRICT_FLAGS, "-O2", "-o", str(tmp_path / "only_header"), str(src)], cc=cc)


def test_the_helpers_pack_what_the_python_encoders_do(cc, tmp_path):
    (tmp_path / WIRE_HEADER).write_text(wire_header())
    src, exe = tmp_path / "pack.c", tmp_path / "pack"
    src.write_text(_PACK)
    run_compiler([*STRICT_FLAGS, "-O2", "-o", str(exe), str(src)], cc=cc)
    lines = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    command = protocol.encode_command(123456789012345, 1.25, -3.5e-7, protocol.FLAG_ENABLED)
    assert bytes.fromhex(lines[0]) == command
    assert bytes.fromhex(lines[1]) == protocol.encode_position(7, 0.001, -0.0625, 9.75, 0)
    assert bytes.fromhex(lines[2]) == protocol.encode_hello(protocol.BYE)
    assert lines[3:5] == ["1", "123456789012345"] and lines[6] == "1"
    assert float(lines[5]) == -3.5e-7  # tolerance: none, the bits round-trip


def test_both_templates_include_the_header_and_keep_no_copy():
    for template in (runner_generator._template(), c_stage.generator._template()):
        assert f'#include "{WIRE_HEADER}"' in template
        for copy in ("void put_u64(", "uint32_t get_u32(", "#define SG_VERSION ", "_BYTES 40"):
            assert copy not in template, copy
    makefile = runner_generator._makefile("pid", "pid_runner")
    assert f"sg_runner.o: sg_runner.c sg_runner_config.h sg_supervisor.h {WIRE_HEADER}" in makefile
