"""Griffe extension: Sphinx roles in docstrings shown as inline code.

The package's numpydoc docstrings use ``:class:`X``` and ``:func:`~a.b``` in
places; the Markdown renderer would show the role literally. This turns each
into `X` (the last component when the target starts with ``~``).
"""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:class|func|mod|meth|data|attr|obj|exc|const):`(~?)([^`]+)`")


def _replace(m: re.Match) -> str:
    target = m.group(2)
    return f"`{target.rsplit('.', 1)[-1] if m.group(1) else target}`"


class RstRoles(griffe.Extension):
    """Rewrite Sphinx cross-reference roles as inline code."""

    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = _ROLE.sub(_replace, obj.docstring.value)
