"""Safe YAML parsing of user files: depth, alias expansion, key types, duplicate keys.

:func:`load_yaml_text` is the parser behind :func:`servogantry.models.files.read_yaml_file`
(see :mod:`servogantry.models.files` for the whole reader and its limits).
"""

from __future__ import annotations

import re
from typing import Any

import yaml

from servogantry.models.base import ParameterError, describe_value

__all__ = ["MAX_DEPTH", "MAX_NODES", "load_yaml_text"]

#: Deepest nesting of lists and mappings in a YAML file (aliases included).
MAX_DEPTH = 50
#: Most values (nodes) in a YAML document, each alias counted with its whole expansion:
#: a configuration file holds hundreds; data belongs in CSV files.
MAX_NODES = 50_000
#: Longest YAML parser message quoted in an error [characters].
_MAX_MESSAGE = 600

_STR_TAG = "tag:yaml.org,2002:str"
_MERGE_TAG = "tag:yaml.org,2002:merge"
_TAG_NAMES = {
    "tag:yaml.org,2002:int": "a number",
    "tag:yaml.org,2002:float": "a number",
    "tag:yaml.org,2002:bool": "a boolean",
    "tag:yaml.org,2002:null": "null",
    "tag:yaml.org,2002:timestamp": "a date",
}


class _LimitError(Exception):
    def __init__(self, mark, message: str) -> None:
        self.mark, self.message = mark, message


class _Loader(yaml.SafeLoader):
    """Safe loader that reads ``1e-3`` as a float (YAML 1.1 wants ``1.0e-3``) and
    stops composing beyond :data:`MAX_DEPTH` levels (before Python's recursion limit)
    or :data:`MAX_NODES` values (before the time to compose them grows long)."""

    _depth = 0
    _nodes = 0

    def compose_node(self, parent, index):
        self._depth += 1
        self._nodes += 1
        try:
            if self._depth > MAX_DEPTH:
                message = f"nested more than {MAX_DEPTH} levels deep"
                raise _LimitError(self.peek_event().start_mark, message)
            if self._nodes > MAX_NODES:
                message = f"more than {MAX_NODES} values; put large data in a CSV file"
                raise _LimitError(self.peek_event().start_mark, message)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _line(node) -> int:
    return node.start_mark.line + 1


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _at(node, path: str) -> str:
    return f"line {_line(node)}" + (f", {path}" if path else "")


def _check_nodes(root: yaml.Node, where: str) -> None:
    """Depth, alias expansion, key types and duplicate keys of a composed document."""
    distinct: set[int] = set()
    visits = 0
    # (node, path, depth, ancestors): ancestors are the ids of the enclosing collections
    stack: list[tuple[yaml.Node, str, int, frozenset]] = [(root, "", 0, frozenset())]
    while stack:
        node, path, depth, ancestors = stack.pop()
        visits += 1
        distinct.add(id(node))
        if visits > MAX_NODES:
            if visits > 2 * len(distinct):
                why = "aliases (*name) expand to more than"
                fix = "write the values out or use fewer aliases"
            else:
                why, fix = "more than", "put large data in a CSV file"
            raise ParameterError(f"{where}: {_at(node, path)}: {why} {MAX_NODES} values; {fix}")
        if depth > MAX_DEPTH:
            raise ParameterError(
                f"{where}: {_at(node, path)}: nested more than {MAX_DEPTH} levels deep"
            )
        if isinstance(node, yaml.ScalarNode):
            continue
        if id(node) in ancestors:
            raise ParameterError(
                f"{where}: {_at(node, path)}: an alias refers to a list or mapping that "
                "contains it (a recursive structure)"
            )
        inner = ancestors | {id(node)}
        if isinstance(node, yaml.SequenceNode):
            for i, item in reversed(list(enumerate(node.value))):
                stack.append((item, f"{path}[{i}]", depth + 1, inner))
            continue
        seen: dict[str, int] = {}
        children = []
        for key, value in node.value:
            if key.tag == _MERGE_TAG:  # "<<: *defaults" merges a mapping in
                children.append((value, path))
                continue
            if not isinstance(key, yaml.ScalarNode) or key.tag != _STR_TAG:
                if isinstance(key, yaml.ScalarNode):
                    shown, kind = key.value, _TAG_NAMES.get(key.tag, key.tag)
                else:
                    shown, kind = "?", "a list or mapping"
                name = describe_value(shown, limit=40).strip("'\"")
                raise ParameterError(
                    f"{where}: line {_line(key)}, {_join(path, name)}: the key {name} is "
                    f"{kind}, not a string; keys must be names (quote it to make it one)"
                )
            name = key.value
            shown = describe_value(name, limit=60)
            if name in seen:
                raise ParameterError(
                    f"{where}: line {_line(key)}: key {shown} given twice in "
                    f"{path or 'the top level'} (first at line {seen[name]}); give it once"
                )
            seen[name] = _line(key)
            children.append((value, _join(path, describe_value(name, limit=60).strip("'\""))))
        for value, child_path in reversed(children):
            stack.append((value, child_path, depth + 1, inner))


def load_yaml_text(text: str, where: str) -> Any:
    """Parse YAML text safely with the checks of the module docstring.

    Parameters
    ----------
    text : str
        The document.
    where : str
        How messages name its source (e.g. ``"scenario file 'a.yaml'"``).

    Returns
    -------
    Any
        The parsed document (None for an empty one).

    Raises
    ------
    ParameterError
        Invalid YAML, more than one document, too deep, too many alias
        expansions, a non-string or duplicate key.
    """
    loader = _Loader(text)
    try:
        try:
            node = loader.get_single_node()
        except _LimitError as deep:
            raise ParameterError(f"{where}: line {deep.mark.line + 1}: {deep.message}") from None
        except yaml.YAMLError as err:
            message = str(err)
            if len(message) > _MAX_MESSAGE:
                message = message[:_MAX_MESSAGE] + " ..."
            raise ParameterError(f"{where}: invalid YAML: {message}") from None
        if node is None:
            return None
        _check_nodes(node, where)
        try:
            return loader.construct_document(node)
        except yaml.YAMLError as err:
            message = str(err)[:_MAX_MESSAGE]
            raise ParameterError(f"{where}: invalid YAML: {message}") from None
        except Exception as err:  # PyYAML's constructors fail oddly on e.g. an empty "!!int"
            detail = describe_value(f"{type(err).__name__}: {err}", limit=200)
            raise ParameterError(f"{where}: a value cannot be read ({detail})") from None
    finally:
        loader.dispose()
