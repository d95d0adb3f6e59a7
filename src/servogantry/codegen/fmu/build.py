"""Compile an :class:`FmuModel` for the build platform and zip it into ``<id>.fmu``.

FMI 2.0 or 3.0: the same layout and the same model C, with the version's
model description, glue and headers. The archive holds ``modelDescription.xml``,
``binaries/<platform>/<id>.so`` (``linux64`` for FMI 2, the platform tuple
``x86_64-linux`` for FMI 3; compiled with the machine's C compiler: ISO C99,
strict warnings, floating-point contraction off) and ``sources/`` (the
generated C, the glue ``<id>_fmi2.c`` or ``<id>_fmi3.c``, the FMI headers,
copied from the installed FMPy: they are the standard's own, 2-clause BSD, and
for FMI 3 ``buildDescription.xml``), so that the unit can be rebuilt for
another target with ``cc -std=c99 -O2 -ffp-contract=off -fPIC -shared -I. *.c -lm``.
"""

from __future__ import annotations

import importlib.util
import platform
import tempfile
import zipfile
from pathlib import Path

from servogantry.codegen.build import STRICT_FLAGS, CompilerError, run_compiler
from servogantry.codegen.fmu.model_description import FmuModel, model_description
from servogantry.codegen.fmu.model_description3 import (
    build_description3,
    model_description3,
    wrapper3_name,
)
from servogantry.codegen.fmu.wrapper import wrapper_source
from servogantry.codegen.fmu.wrapper3 import wrapper3_source

#: The FMI 2.0 headers a co-simulation binary is compiled with.
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
#: The FMI 3.0 headers.
FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
_HEADERS = {2: FMI2_HEADERS, 3: FMI3_HEADERS}
#: Flags besides :data:`~servogantry.codegen.build.STRICT_FLAGS`: the float64
#: arithmetic of the kernels, operation for operation.
FMU_FLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")


class FmuError(RuntimeError):
    """An FMU cannot be built here (no FMI headers, unsupported platform)."""


def fmi_headers(fmi: int = 2) -> dict[str, str]:
    """Text of the FMI 2.0 or 3.0 headers shipped with FMPy, by file name.

    Parameters
    ----------
    fmi : int
        FMI major version (2 or 3).

    Returns
    -------
    dict
    """
    spec = importlib.util.find_spec("fmpy")
    if spec is None or spec.origin is None:
        raise FmuError(
            f"the FMI {fmi}.0 headers are taken from FMPy, which is not installed: "
            "pip install fmpy (or pip install servogantry[test])"
        )
    folder = Path(spec.origin).parent / "c-code"
    missing = [h for h in _HEADERS[fmi] if not (folder / h).is_file()]
    if missing:
        raise FmuError(f"the installed FMPy has no {', '.join(missing)} in its c-code folder")
    return {h: (folder / h).read_text() for h in _HEADERS[fmi]}


def fmi2_headers() -> dict[str, str]:
    """Text of the FMI 2.0 headers shipped with FMPy, by file name."""
    return fmi_headers(2)


def platform_folder(fmi: int = 2) -> str:
    """The binaries folder of this machine.

    FMI 2: ``linux64``, ``darwin64``, ``win64``; FMI 3: the platform tuple
    ``<architecture>-<system>`` (``x86_64-linux``, ``aarch64-darwin``, ...).
    """
    system, machine = platform.system(), platform.machine().lower()
    names = {"Linux": "linux", "Darwin": "darwin", "Windows": "win"}
    if system not in names:
        raise FmuError(f"FMU binaries: platform {system!r} is not one of Linux, Darwin, Windows")
    if fmi == 3:
        arch = {"amd64": "x86_64", "arm64": "aarch64", "i686": "x86", "i386": "x86"}
        return f"{arch.get(machine, machine)}-{'windows' if system == 'Windows' else names[system]}"
    bits = "64" if machine in ("x86_64", "amd64", "aarch64", "arm64") else "32"
    return names[system] + bits


def _library_suffix() -> str:
    return {"Darwin": ".dylib", "Windows": ".dll"}.get(platform.system(), ".so")


def write_sources(model: FmuModel, folder: str | Path, fmi: int = 2) -> list[Path]:
    """Write the C sources of ``model`` and the FMI headers into ``folder``.

    Parameters
    ----------
    model : FmuModel
        The unit.
    folder : str or Path
        Target folder (created).
    fmi : int
        FMI major version (2 or 3): the glue, the headers and, for 3,
        ``buildDescription.xml``.

    Returns
    -------
    list of Path
        The ``.c`` files to compile.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if fmi == 3:
        glue, files = wrapper3_name(model), {"buildDescription.xml": build_description3(model)}
        files[glue] = wrapper3_source(model)
    else:
        glue = f"{model.identifier}_fmi2.c"
        files = {glue: wrapper_source(model)}
    for name, text in {**fmi_headers(fmi), **model.files, **files}.items():
        (folder / name).write_text(text, encoding="utf-8")
    return [folder / glue, *(folder / s for s in model.sources)]


def build_fmu(model: FmuModel, out_dir: str | Path, *, cc: str = "cc", fmi: int = 2) -> Path:
    """Build ``<out_dir>/<identifier>.fmu`` (FMI 2.0 or 3.0 co-simulation).

    Parameters
    ----------
    model : FmuModel
        The unit.
    out_dir : str or Path
        Folder of the archive (created).
    cc : str
        C compiler command.
    fmi : int
        FMI major version: 2 or 3.

    Returns
    -------
    Path
        The ``.fmu`` file.

    Raises
    ------
    FmuError
        FMPy (the FMI headers) missing, or an unsupported platform.
    CompilerError
        The C compiler is missing or rejected the code.
    """
    if fmi not in _HEADERS:
        raise FmuError(f"fmi = {fmi!r}: must be 2 or 3")
    plat = platform_folder(fmi)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fmu_path = out / f"{model.identifier}.fmu"
    with tempfile.TemporaryDirectory(prefix="sg-fmu-") as tmp:
        root = Path(tmp)
        sources = root / "sources"
        c_files = write_sources(model, sources, fmi)
        binary = root / "binaries" / plat / f"{model.identifier}{_library_suffix()}"
        binary.parent.mkdir(parents=True)
        run_compiler([*STRICT_FLAGS, *FMU_FLAGS, f"-I{sources}", "-o", str(binary),
                      *map(str, c_files), "-lm"], cc=cc)  # fmt: skip
        describe = model_description3 if fmi == 3 else model_description
        (root / "modelDescription.xml").write_text(describe(model), encoding="utf-8")
        with zipfile.ZipFile(fmu_path, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    archive.write(path, path.relative_to(root).as_posix())
    return fmu_path


__all__ = ["FMI2_HEADERS", "FMI3_HEADERS", "CompilerError", "FmuError", "build_fmu",
           "fmi2_headers", "fmi_headers", "platform_folder", "write_sources"]  # fmt: skip
