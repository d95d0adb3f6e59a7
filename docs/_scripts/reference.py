"""Generated reference pages of the docs: API pages and the scenario-file reference.

Everything here reads the installed package at build time (``mkdocs build``
calls it through ``gen_pages.py``), so the pages cannot drift from the code:

- :func:`api_pages`: one page per public package, one mkdocstrings entry per
  name of its ``__all__`` (each object documented once, at its home package;
  the other packages that re-export it link there);
- :func:`scenario_file_reference`: every key of a scenario file, its type,
  unit, allowed range and default, read from the pydantic parameter models
  and the registries of friction models, trajectory kinds and controllers.

No mkdocs import: the tests (``tests/test_docs_reference.py``) call these
functions directly.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import re
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The public packages and modules, in the order of the API reference.
PUBLIC_PACKAGES = (
    "servogantry",
    "servogantry.simulation",
    "servogantry.controllers",
    "servogantry.models",
    "servogantry.models.friction",
    "servogantry.frequency",
    "servogantry.comparison",
    "servogantry.envs",
    "servogantry.tuning",
    "servogantry.records",
    "servogantry.identification",
    "servogantry.sweeps",
    "servogantry.codegen",
    "servogantry.realtime",
)

#: One line on each public package, for the index of the API reference.
PACKAGE_SUMMARIES = {
    "servogantry": "the short user-facing set: simulate, parameters, results",
    "servogantry.simulation": "sampled-data engine, batch runs, trajectories, paths, "
    "results, metrics, scenarios",
    "servogantry.controllers": "the control laws (ASMC, SMC, PID, PD, PID + LuGre), velocity "
    "estimation, custom controllers, the registry",
    "servogantry.models": "plant (1)-(3), friction (4)-(6), sensor and disturbance parameters",
    "servogantry.models.friction": "the friction models and their compiled kernels "
    "(also importable as servogantry.friction)",
    "servogantry.frequency": "linear models (python-control) and frequency-response "
    "measurement with margins",
    "servogantry.comparison": "run and write comparisons under both protocols, figures",
    "servogantry.envs": "Gymnasium environments on the compiled loop",
    "servogantry.tuning": "the equal-activity tuner (protocol 2) and stored tuned gains",
    "servogantry.records": "the reading layer of measured records: record files; text, "
    "Parquet, MATLAB, TDMS, MDF 4; units and gains (pint); one time grid; provenance",
    "servogantry.identification": "experiments, data checks, fits of plant and friction",
    "servogantry.sweeps": "sweep files: parsing, validation, expansion",
    "servogantry.codegen": "C99 code generation from the controller kernels, C in the loop",
    "servogantry.realtime": "real-time loop, safety supervisor, hardware interface, "
    "virtual hardware, faults",
}


def api_page_path(package: str) -> str:
    """Docs path of the API page of ``package`` (``api/<name>.md``)."""
    return f"api/{package}.md"


def public_names(package: str) -> list[str]:
    """The public names of a package or module.

    The ``__all__`` list when the module has one; otherwise every top-level
    class, function and assignment of the module's own source whose name does
    not start with an underscore (imports excluded).
    """
    module = importlib.import_module(package)
    names = getattr(module, "__all__", None)
    if names is not None:
        return list(names)
    tree = ast.parse(inspect.getsource(module))
    found: list[str] = []
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            found.append(node.name)
        elif isinstance(node, ast.Assign):
            found += [t.id for t in node.targets if isinstance(t, ast.Name)]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            found.append(node.target.id)
    return [n for n in dict.fromkeys(found) if not n.startswith("_")]


@dataclass(frozen=True)
class ApiEntry:
    """One public name of one package, and where it is documented."""

    package: str
    name: str
    home: str  # the package whose page documents it

    @property
    def path(self) -> str:
        """The public import path, ``package.name``."""
        return f"{self.package}.{self.name}"

    @property
    def identifier(self) -> str:
        """The mkdocstrings identifier (and anchor) of the documented entry."""
        return f"{self.home}.{self.name}"


def _defining_module(obj: object) -> str:
    if isinstance(obj, types.ModuleType):
        return obj.__name__
    return getattr(obj, "__module__", None) or ""


def api_entries() -> list[ApiEntry]:
    """Every (package, name) of the public API with the package that documents it.

    An object exported by several packages (``servogantry.Axis`` is
    ``servogantry.models.Axis``) is documented once: in the exporting package
    whose name is the longest prefix of the module that defines it (else the
    longest exporting package name).
    """
    exported: dict[tuple[str, int], list[str]] = {}
    order: list[tuple[str, str, tuple[str, int]]] = []
    for package in PUBLIC_PACKAGES:
        module = importlib.import_module(package)
        for name in public_names(package):
            obj = getattr(module, name)
            key = (name, id(obj))
            exported.setdefault(key, []).append(package)
            order.append((package, name, key))
    homes: dict[tuple[str, int], str] = {}
    for key, packages in exported.items():
        name = key[0]
        obj = getattr(importlib.import_module(packages[0]), name)
        where = _defining_module(obj)
        prefixes = [p for p in packages if where == p or where.startswith(p + ".")]
        homes[key] = max(prefixes or packages, key=len)
    return [ApiEntry(package, name, homes[key]) for package, name, key in order]


def _summary(obj: object) -> str:
    """First line of an object's own docstring (for short data: its value)."""
    if not (inspect.isclass(obj) or callable(obj) or isinstance(obj, types.ModuleType)):
        text = repr(obj)
        return f"`{text}`" if isinstance(obj, str | int | float) and len(text) < 40 else ""
    doc = inspect.getdoc(obj) or ""
    line = doc.strip().split("\n\n", 1)[0].replace("\n", " ")
    return _cell(_rst_to_md(line))


def _kind(obj: object) -> str:
    if isinstance(obj, types.ModuleType):
        return "module"
    if inspect.isclass(obj):
        return "class"
    if callable(obj):
        return "function"
    return "data"


def api_pages() -> dict[str, str]:
    """The Markdown of every API page, by docs path (plus the index ``api/index.md``)."""
    entries = api_entries()
    pages: dict[str, str] = {}
    index = [
        "# API reference",
        "",
        "Generated from the docstrings when the site is built: one page per public",
        "package, one entry per name of its `__all__` (for `servogantry.models.friction`,",
        "which has none, its public top-level names). An object exported by several",
        "packages is documented once, at its home package, and linked from the others.",
        "",
        "| package | contents |",
        "|---|---|",
    ]
    for package in PUBLIC_PACKAGES:
        index.append(f"| [`{package}`]({package}.md) | {PACKAGE_SUMMARIES.get(package, '')} |")
    pages["api/index.md"] = "\n".join(index) + "\n"
    for package in PUBLIC_PACKAGES:
        module = importlib.import_module(package)
        own = [e for e in entries if e.package == package]
        lines = [
            f"# `{package}`",
            "",
            f"::: {package}",
            "    options:",
            "      members: false",
            "      show_root_heading: false",
            "      show_root_toc_entry: false",
            "",
            "| name | kind | summary |",
            "|---|---|---|",
        ]
        for e in own:
            obj = getattr(module, e.name)
            where = "" if e.home == package else f" (documented in `{e.home}`)"
            lines.append(
                f"| [`{e.name}`][{e.identifier}] | {_kind(obj)}{where} | {_summary(obj)} |"
            )
        lines.append("")
        for e in own:
            if e.home == package:
                lines += [f"::: {e.identifier}", ""]
        pages[api_page_path(package)] = "\n".join(lines)
    return pages


# --- the scenario file ------------------------------------------------------------------------

_PARAM_LINE = re.compile(r"^(\S[^:]*?)(?:\s*:\s*(.*))?$")
_UNDERLINE = re.compile(r"^\s*-{3,}\s*$")


def _rst_to_md(text: str) -> str:
    """``code`` -> `code`, :class:`X` -> `X`, collapse whitespace."""
    text = re.sub(r":(?:class|func|mod|meth|data|attr):`~?([^`]+)`", r"`\1`", text)
    text = text.replace("``", "`")
    return " ".join(text.split())


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell: pipes escaped outside code spans."""
    parts = re.split(r"(`[^`]*`)", text.replace("\n", " "))
    return "".join(p if p.startswith("`") else p.replace("|", "\\|") for p in parts)


def _store(found: dict[str, str], names: list[str], text: list[str]) -> None:
    """One parameter line's description; a line naming several fields says which."""
    description = " ".join(text)
    if len(names) > 1:
        description = f"({', '.join(names)}) {description}"
    for n in names:
        found[n] = description


def docstring_parameters(cls: type) -> dict[str, str]:
    """Field name -> description, from the numpydoc Parameters sections along the MRO."""
    found: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        doc = vars(klass).get("__doc__")
        if not doc:
            continue
        lines = inspect.cleandoc(doc).splitlines()
        i = 0
        while i < len(lines) - 1:
            header = lines[i].strip()
            if header in ("Parameters", "Other Parameters") and _UNDERLINE.match(lines[i + 1]):
                i += 2
                names: list[str] = []
                text: list[str] = []
                while i < len(lines):
                    line = lines[i]
                    nxt = lines[i + 1] if i + 1 < len(lines) else ""
                    if line.strip() and _UNDERLINE.match(nxt):
                        break
                    if line.strip() and not line[0].isspace():
                        _store(found, names, text)
                        head = line.split(":", 1)[0]
                        names = [n.strip().lstrip("*") for n in head.split(",") if n.strip()]
                        text = []
                    elif line.strip():
                        text.append(line.strip())
                    i += 1
                _store(found, names, text)
            else:
                i += 1
    return found


def _unit(*texts: str | None) -> str:
    """The unit ``[...]`` of the first text that gives one ('' if none)."""
    for text in texts:
        if not text:
            continue
        for m in re.finditer(r"\[([^\]\[]+)\]", text):
            unit = m.group(1).strip()
            if "," not in unit:  # [low, high] ranges are not units
                return unit
    return ""


def _number(x: Any) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return repr(x)
    return str(x)


def _range(field) -> str:
    """Bounds of a pydantic field from its annotated-types metadata."""
    parts = []
    for m in field.metadata:
        for attr, sign in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            value = getattr(m, attr, None)
            if value is not None:
                parts.append(f"{sign} {_number(value)}")
    return ", ".join(parts)


def _flow(value: Any) -> str:
    """A value as one line of flow-style YAML."""
    import yaml

    if hasattr(value, "model_dump"):
        value = value.model_dump(mode="json")
    elif isinstance(value, tuple | list):
        value = [v.model_dump(mode="json") if hasattr(v, "model_dump") else v for v in value]
    return yaml.safe_dump(value, default_flow_style=True, sort_keys=False, width=10_000).strip()


def _yaml_value(value: Any) -> str:
    """A default as it is written in YAML."""
    if isinstance(value, tuple | list) and any(hasattr(v, "model_dump") for v in value):
        return f"`{_flow(value)}`"
    if value is None:
        return "`null`"
    if isinstance(value, bool | int | float):
        return f"`{_number(value)}`"
    if isinstance(value, str):
        return f'`"{value}"`' if value == "" else f"`{value}`"
    if isinstance(value, tuple | list):
        return "`[" + ", ".join(_yaml_value(v).strip("`") for v in value) + "]`"
    if isinstance(value, dict):
        return "`{}`" if not value else f"`{value}`"
    return f"`{value}`"


class SchemaContext:
    """How nested parameter types are named and linked in the reference."""

    def __init__(self) -> None:
        from servogantry.controllers import Controller
        from servogantry.models import FrictionModel, Params
        from servogantry.simulation import Trajectory, Trajectory2D

        self.Params = Params
        self.FrictionModel = FrictionModel
        self.Trajectory = Trajectory
        self.Trajectory2D = Trajectory2D
        self.Controller = Controller
        #: anchors of the sections documenting a model class
        self.sections: dict[type, str] = {}

    def type_text(self, annotation: Any) -> str:
        origin = typing.get_origin(annotation)
        args = typing.get_args(annotation)
        if annotation is type(None):
            return "null"
        if origin is typing.Annotated:
            return self.type_text(args[0])
        if origin is typing.Literal:
            return "one of " + ", ".join(f"`{a}`" for a in args)
        if origin in (typing.Union, types.UnionType):
            texts = [self.type_text(a) for a in args if a is not type(None)]
            if type(None) in args:
                texts.append("`null`")
            return " or ".join(dict.fromkeys(texts))
        if origin is tuple:
            if len(args) == 2 and args[1] is Ellipsis:
                return f"list of {self.type_text(args[0])}"
            return "[" + ", ".join(self.type_text(a) for a in args) + "]"
        if origin is dict:
            return "mapping"
        if annotation is typing.Any:
            return "any"
        if inspect.isclass(annotation):
            if issubclass(annotation, self.FrictionModel):
                return "[friction model](#friction-models) (mapping with `model:`)"
            if issubclass(annotation, self.Trajectory | self.Trajectory2D):
                return "[trajectory](#trajectories) (mapping with `kind:`)"
            if issubclass(annotation, self.Params):
                anchor = self.sections.get(annotation)
                name = annotation.__name__
                return f"[{name}](#{anchor}) (mapping)" if anchor else f"{name} (mapping)"
            return annotation.__name__
        return str(annotation).replace("typing.", "")

    def default_text(self, field) -> str:
        from pydantic_core import PydanticUndefined

        if field.default is PydanticUndefined and field.default_factory is None:
            return "required"
        value = field.get_default(call_default_factory=True)
        if isinstance(value, self.Params):
            return self._model_default(value)
        return _yaml_value(value)

    def _model_default(self, value) -> str:
        cls = type(value)
        tag = ""
        if isinstance(value, self.FrictionModel):
            from servogantry.models import FRICTION_MODELS

            tag = next(k for k, c in FRICTION_MODELS.items() if c is cls)
            tag = f"`model: {tag}`"
        elif isinstance(value, self.Trajectory | self.Trajectory2D):
            tag = f"`kind: {value.kind}`"
        try:
            plain = cls()
        except Exception:
            plain = None
        changed = {}
        if plain is not None:
            changed = {
                k: v for k, v in value.model_dump().items() if v != plain.model_dump().get(k)
            }
        text = ", ".join(f"`{k}: {_yaml_value(v).strip('`')}`" for k, v in changed.items())
        base = f"{tag} with its defaults" if tag else "its defaults"
        return f"{base}, except {text}" if text else base


def field_table(cls: type, ctx: SchemaContext, skip: tuple[str, ...] = ()) -> str:
    """The Markdown table of the fields of the parameter model ``cls``."""
    described = docstring_parameters(cls)
    rows = [
        "| key | type | unit | allowed | default | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for name, field in cls.model_fields.items():
        if name in skip:
            continue
        text = described.get(name) or field.description or ""
        unit = _unit(field.description, text)
        allowed = _range(field)
        rows.append(
            "| "
            + " | ".join(
                [
                    f"`{name}`",
                    _cell(ctx.type_text(field.annotation)),
                    _cell(f"`{unit}`" if unit else ""),
                    _cell(allowed),
                    _cell(ctx.default_text(field)),
                    _cell(_rst_to_md(text)),
                ]
            )
            + " |"
        )
    return "\n".join(rows) + "\n"


def _class_summary(cls: type) -> str:
    doc = inspect.getdoc(cls) or ""
    paragraph = doc.split("\n\n", 1)[0]
    return _rst_to_md(paragraph)


def _trajectory_registries() -> tuple[dict[str, type], dict[str, type]]:
    from servogantry.simulation.paths import TRAJECTORIES_2D
    from servogantry.simulation.trajectories import TRAJECTORIES

    return dict(TRAJECTORIES), dict(TRAJECTORIES_2D)


def _segment_models() -> list[type]:
    from servogantry.simulation.paths import ArcSegment, LineSegment

    return [LineSegment, ArcSegment]


def _tagged_sections(level: str, key: str, prefix: str, registry: dict, ctx) -> list[str]:
    """One section per entry of ``registry`` (tag -> model): heading ``key: tag``, anchor
    ``prefix-tag``, the model's summary and field table."""
    out: list[str] = []
    for tag, cls in registry.items():
        out += [
            f"{level} `{key}: {tag}` {{#{prefix}-{tag}}}",
            "",
            f"`{cls.__name__}`: {_class_summary(cls)}",
            "",
            field_table(cls, ctx),
        ]
    return out


def _public_path(cls: type) -> str:
    """``servogantry.Name`` if the top level exports ``cls``, else its public package's."""
    import servogantry

    if getattr(servogantry, cls.__name__, None) is cls:
        return f"servogantry.{cls.__name__}"
    return ".".join([*cls.__module__.split(".")[:2], cls.__name__])


def parameter_sections() -> dict[str, type]:
    """Anchor of the scenario reference's section of each nested parameter set."""
    from servogantry.controllers import VelocityEstimator
    from servogantry.models import Actuator, Axis, Disturbance, Dynamics, Mode, Sensor, TwoMass
    from servogantry.realtime import SupervisorConfig
    from servogantry.simulation import Coupling, Integrator

    return {
        "axis": Axis,
        "sensor": Sensor,
        "disturbance": Disturbance,
        "integrator": Integrator,
        "coupling": Coupling,
        "dynamics": Dynamics,
        "two-mass": TwoMass,
        "mode": Mode,
        "actuator": Actuator,
        "velocity": VelocityEstimator,
        "supervisor": SupervisorConfig,
    }


def scenario_file_reference() -> str:
    """The scenario-file reference page (Markdown), generated from the models."""
    from servogantry.controllers import CONTROLLERS, VelocityEstimator
    from servogantry.controllers.filters import FILTER_KINDS
    from servogantry.models import (
        FRICTION_MODELS,
        Actuator,
        Axis,
        Disturbance,
        Dynamics,
        Mode,
        Sensor,
        TwoMass,
    )
    from servogantry.realtime import SupervisorConfig
    from servogantry.simulation import Coupling, Integrator, Scenario

    ctx = SchemaContext()
    one_d, two_d = _trajectory_registries()
    segments = _segment_models()
    for anchor, cls in parameter_sections().items():
        ctx.sections[cls] = anchor
    for cls in segments:
        ctx.sections[cls] = f"segment-{cls.model_fields['type'].default}"

    out: list[str] = [
        "# Scenario file reference",
        "",
        "Generated from the parameter models when the site is built (`Scenario`,",
        "`Axis`, `LuGre` and the other friction models, `Sensor`, `Disturbance`,",
        "`Integrator`, `Coupling`, every trajectory kind, every controller's gains,",
        "`SupervisorConfig`): what is listed here is what the loader accepts.",
        "A scenario file is YAML, read with a safe loader that also reads `1e-3` as a",
        "float. Every key is optional. Unknown keys, values of the wrong type and values",
        "out of range are refused with a message naming the key, the value and what is",
        "allowed. Lists are stored as tuples. Integers are accepted where a float is",
        "expected, but strings are not.",
        "Units are SI; `[-]` means dimensionless. How to start a file: see",
        "[Scenarios](../scenarios.md).",
        "",
        "## Top level {#top-level}",
        "",
        "The keys of `servogantry.simulation.Scenario`. The `*_y` keys, `coupling` and",
        "`contour_window` are only used by a scenario whose trajectory is 2-D, which runs",
        "on the X-Y gantry. For such a scenario the plain keys (`axis`, `friction`, ...)",
        "describe the X axis.",
        "",
        field_table(Scenario, ctx),
        "`gains` maps a controller name (a key of `servogantry.controllers.CONTROLLERS`)",
        "to overrides of that controller's parameters ([Controller gains](#controller-gains)),",
        "for example `gains: {asmc: {l0: 20.0, surface: integral}, pid: {bandwidth_hz: 30}}`.",
        "The overrides are validated when the file is loaded.",
        "",
        "`supervisor` is read only by `servogantry realtime` (and",
        "`servogantry.realtime.load_supervised_scenario`), see [supervisor](#supervisor).",
        "",
    ]
    for title, anchor, cls, note in (
        ("axis", "axis", Axis, "Used by `axis`, `nominal_axis`, `axis_y` and `nominal_axis_y`."),
        ("sensor", "sensor", Sensor, "Used by `sensor` and `sensor_y`."),
        ("disturbance", "disturbance", Disturbance, "Used by `disturbance` and `disturbance_y`."),
        ("integrator", "integrator", Integrator, "How the plant is integrated between samples."),
        ("coupling", "coupling", Coupling, "Gantry only."),
        (
            "dynamics",
            "dynamics",
            Dynamics,
            "Single-axis scenarios; see [Flexible stages and actuators](../dynamics.md).",
        ),
        (
            "dynamics.two_mass",
            "two-mass",
            TwoMass,
            "Give `stiffness` and `damping`, or "
            "`frequency_hz` and `damping_ratio` of the coupling mode instead.",
        ),
        ("dynamics.modes[i]", "mode", Mode, "Each entry of `modes`."),
        ("dynamics.actuator", "actuator", Actuator, ""),
    ):
        out += [
            f"## {title} {{#{anchor}}}",
            "",
            f"`{_public_path(cls)}`: {_class_summary(cls)} {note}",
            "",
            field_table(cls, ctx),
        ]

    out += [
        "## Command filters {#command-filters}",
        "",
        "`command_filters` is a list of mappings whose `kind:` key names one of the",
        "filters below, applied in order to every controller's command before the clip,",
        "for example `command_filters: [{kind: notch, frequency_hz: 300.0}]`; see",
        "[Command filters](../filters.md). Every frequency must be below the Nyquist",
        "frequency `1 / (2 Ts)`.",
        "",
    ]
    out += _tagged_sections("###", "kind", "filter", FILTER_KINDS, ctx)

    out += [
        "## Friction models {#friction-models}",
        "",
        "`friction`, `nominal_friction`, `friction_y` and `nominal_friction_y` are",
        "mappings whose `model:` key names one of the models below. The other keys are",
        "that model's fields, for example `friction: {model: lugre, Fc: 1.2, Fs: 1.8}`.",
        "",
    ]
    out += _tagged_sections("###", "model", "friction", FRICTION_MODELS, ctx)

    out += [
        "## Trajectories {#trajectories}",
        "",
        "`trajectory` is a mapping whose `kind:` key names one of the kinds below. The",
        "other keys are that kind's fields, for example",
        "`trajectory: {kind: chirp, amplitude: 5.0e-4, f0: 0.1, f1: 10.0}`.",
        "A 1-D kind drives one axis. A 2-D kind drives the X-Y gantry.",
        "",
        "### One axis",
        "",
    ]
    out += _tagged_sections("####", "kind", "trajectory", one_d, ctx)
    out += ["### X-Y gantry", ""]
    out += _tagged_sections("####", "kind", "trajectory", two_d, ctx)
    out += [
        "#### Path segments",
        "",
        "The `segments` of `kind: path` are mappings whose `type:` key is `line` or `arc`:",
        "",
    ]
    for cls in segments:
        tag = cls.model_fields["type"].default
        out += [
            f"##### `type: {tag}` {{#segment-{tag}}}",
            "",
            f"`{cls.__name__}`: {_class_summary(cls)}",
            "",
            field_table(cls, ctx),
        ]

    out += [
        "## Controller gains {#controller-gains}",
        "",
        "The keys of `gains.<controller>`: each controller's parameters, with",
        "`velocity` a nested mapping of the [velocity estimator](#velocity).",
        "Where `lam`, `k1` or `dead_zone` default to `null`, the value is derived",
        "from another field, as the meaning says.",
        "",
    ]
    for name, cls in CONTROLLERS.items():
        out += [
            f"### `{name}` {{#gains-{name}}}",
            "",
            f"`{cls.__name__}`: {_class_summary(cls)}",
            "",
            field_table(cls, ctx),
        ]
    out += [
        "### velocity {#velocity}",
        "",
        f"`VelocityEstimator`: {_class_summary(VelocityEstimator)}",
        "",
        field_table(VelocityEstimator, ctx),
        "## supervisor {#supervisor}",
        "",
        f"`SupervisorConfig`: {_class_summary(SupervisorConfig)} A `supervisor:`"
        " section is read by `servogantry realtime`. It is not a `Scenario` key:"
        " `servogantry run` refuses it.",
        "",
        field_table(SupervisorConfig, ctx),
    ]
    return "\n".join(out)


def scenario_reference_keys() -> dict[str, list[str]]:
    """What the scenario reference must document: section anchor -> field names (tests)."""
    from servogantry.controllers import CONTROLLERS
    from servogantry.controllers.filters import FILTER_KINDS
    from servogantry.models import FRICTION_MODELS
    from servogantry.simulation import Scenario

    one_d, two_d = _trajectory_registries()
    models: dict[str, type] = {"top-level": Scenario, **parameter_sections()}
    models |= {f"friction-{k}": c for k, c in FRICTION_MODELS.items()}
    models |= {f"filter-{k}": c for k, c in FILTER_KINDS.items()}
    models |= {f"trajectory-{k}": c for k, c in {**one_d, **two_d}.items()}
    models |= {f"gains-{k}": c for k, c in CONTROLLERS.items()}
    models |= {f"segment-{c.model_fields['type'].default}": c for c in _segment_models()}
    return {k: list(c.model_fields) for k, c in models.items()}


# --- examples ----------------------------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES_DIR = ROOT / "examples"


def example_scripts() -> list[Path]:
    """The numbered example scripts (the ones ``tests/test_examples.py`` runs)."""
    return sorted(EXAMPLES_DIR.glob("[0-9][0-9]_*.py"))
