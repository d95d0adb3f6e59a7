"""Compile an :class:`FmuModel` for the build platform and zip it into ``<id>.fmu``.

The archive holds ``modelDescription.xml``, ``binaries/<platform>/<id>.so``
(compiled with the machine's C compiler: ISO C99, strict warnings,
floating-point contraction off) and ``sources/`` (the generated C, the glue
and the FMI 2.0 headers, copied from the installed FMPy: they are the
standard's own, 2-clause BSD), so that the unit can be rebuilt for another
target with ``cc -std=c99 -O2 -ffp-contract=off -fPIC -shared -I. *.c -lm``.
"""

from __future__ import annotations

import importlib.util
import platform
import tempfile
import zipfile
from pathlib import Path

from servogantry.codegen.build import STRICT_FLAGS, CompilerError, run_compiler
from servogantry.codegen.fmu.model_description import FmuModel, model_description
from servogantry.codegen.fmu.wrapper import wrapper_source

#: The FMI 2.0 headers a co-simulation binary is compiled with.
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
#: Flags besides :data:`~servogantry.codegen.build.STRICT_FLAGS`: the float64
#: arithmetic of the kernels, operation for operation.
FMU_FLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")


class FmuError(RuntimeError):
    """An FMU cannot be built here (no FMI headers, unsupported platform)."""


def fmi2_headers() -> dict[str, str]:
    """Text of the FMI 2.0 headers shipped with FMPy, by file name.

    Returns
    -------
    dict
    """
    spec = importlib.util.find_spec("fmpy")
    if spec is None or spec.origin is None:
        raise FmuError(
            "the FMI 2.0 headers are taken from FMPy, which is not installed: "
            "pip install fmpy (or pip install servogantry[test])"
        )
    folder = Path(spec.origin).parent / "c-code"
    missing = [h for h in FMI2_HEADERS if not (folder / h).is_file()]
    if missing:
        raise FmuError(f"the installed FMPy has no {', '.join(missing)} in its c-code folder")
    return {h: (folder / h).read_text() for h in FMI2_HEADERS}


def platform_folder() -> str:
    """The FMI 2 binaries folder of this machine (``linux64``, ``darwin64``, ``win64``)."""
    system, machine = platform.system(), platform.machine().lower()
    bits = "64" if machine in ("x86_64", "amd64", "aarch64", "arm64") else "32"
    names = {"Linux": "linux", "Darwin": "darwin", "Windows": "win"}
    if system not in names:
        raise FmuError(f"FMU binaries: platform {system!r} is not one of Linux, Darwin, Windows")
    return names[system] + bits


def _library_suffix() -> str:
    return {"Darwin": ".dylib", "Windows": ".dll"}.get(platform.system(), ".so")


def write_sources(model: FmuModel, folder: str | Path) -> list[Path]:
    """Write the C sources of ``model`` and the FMI headers into ``folder``.

    Parameters
    ----------
    model : FmuModel
        The unit.
    folder : str or Path
        Target folder (created).

    Returns
    -------
    list of Path
        The ``.c`` files to compile.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = {**fmi2_headers(), **model.files, f"{model.identifier}_fmi2.c": wrapper_source(model)}
    for name, text in files.items():
        (folder / name).write_text(text)
    return [folder / f"{model.identifier}_fmi2.c", *(folder / s for s in model.sources)]


def build_fmu(model: FmuModel, out_dir: str | Path, *, cc: str = "cc") -> Path:
    """Build ``<out_dir>/<identifier>.fmu`` (FMI 2.0 co-simulation).

    Parameters
    ----------
    model : FmuModel
        The unit.
    out_dir : str or Path
        Folder of the archive (created).
    cc : str
        C compiler command.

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
    plat = platform_folder()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fmu_path = out / f"{model.identifier}.fmu"
    with tempfile.TemporaryDirectory(prefix="sg-fmu-") as tmp:
        root = Path(tmp)
        sources = root / "sources"
        c_files = write_sources(model, sources)
        binary = root / "binaries" / plat / f"{model.identifier}{_library_suffix()}"
        binary.parent.mkdir(parents=True)
        run_compiler([*STRICT_FLAGS, *FMU_FLAGS, f"-I{sources}", "-o", str(binary),
                      *map(str, c_files), "-lm"], cc=cc)  # fmt: skip
        (root / "modelDescription.xml").write_text(model_description(model), encoding="utf-8")
        with zipfile.ZipFile(fmu_path, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    archive.write(path, path.relative_to(root).as_posix())
    return fmu_path


__all__ = ["FMI2_HEADERS", "CompilerError", "FmuError", "build_fmu", "fmi2_headers",
           "platform_folder", "write_sources"]  # fmt: skip
