"""The C header of the UDP wire format, shared by the generated runner and virtual stage.

``templates/sg_wire.h`` (shipped with the package) holds the constants of
protocol version 2 (:mod:`servogantry.realtime.protocol` is the
specification) and the little-endian ``put_``/``get_`` helpers; the runner
folder (:mod:`servogantry.codegen.runner`) and the stage's build folder
(:mod:`servogantry.codegen.stage`) get a copy beside their C source, which
includes it as ``"sg_wire.h"``.
"""

from __future__ import annotations

from importlib import resources

#: File name of the header (in ``templates/`` and beside the C that includes it).
WIRE_HEADER = "sg_wire.h"


def wire_header() -> str:
    """The text of ``sg_wire.h``.

    Returns
    -------
    str
    """
    return resources.files(__package__).joinpath("templates", WIRE_HEADER).read_text("utf-8")
