"""Units on every axis of a figure: the check the figure tests share.

An axis that shows tick labels (numbers) names its quantity and its unit in
brackets: ``time [s]``, ``error [µm]``, ``coherence [-]``, ``gain [dB]``. An
axis whose ticks are names (controllers, scenarios) has no unit and is not
checked; an axis whose tick labels are hidden (the upper panels of a shared x
axis) is named by the panel that shows them.
"""

from __future__ import annotations

import re

UNIT = re.compile(r"\[[^\]]+\]")


def _is_number(text: str) -> bool:
    text = re.sub(r"[$\\{}]|mathdefault", "", text).replace("\N{MINUS SIGN}", "-")
    text = text.replace("times10^", "e").replace("^", "e")
    try:
        float(text)
    except ValueError:
        return False
    return True


def axes_without_units(fig) -> list[str]:
    """``"panel title: x axis 'label'"`` for every axis with tick labels and no ``[unit]``."""
    fig.canvas.draw()  # tick labels get their text when drawn
    missing = []
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            shown = [
                t.get_text()
                for t in axis.get_ticklabels(which="both")
                if t.get_visible() and t.get_text()
            ]
            if not shown:
                continue
            if not all(_is_number(t) for t in shown):
                continue  # categories: no unit
            label = axis.get_label_text()
            if not UNIT.search(label):
                missing.append(f"{ax.get_title() or '(no title)'}: {name} axis {label!r}")
    return missing
