"""Named configurations of the ASMC law (:mod:`servogantry.controllers.asmc`): the same
kernel, other defaults.

- ``asmc-integral``, the ASMC to run: the integral surface and desired compensation of
  section 10, and ``theta3_hat = sigma0 theta2_hat`` (an identity of eq. (7), so one
  estimate less to adapt). ``asmc`` stays exactly the paper's law.
- ``asmc-fixed``, an ablation: adaptation off, estimates at their nominal values.
"""

from __future__ import annotations

from typing import ClassVar, Literal

from servogantry.controllers.asmc import ASMC


class ASMCIntegral(ASMC):
    """The recommended ASMC: :class:`ASMC` with ``surface="integral"``,
    ``compensation="desired"`` and ``couple_theta23=True`` by default (each may still be
    set); every other parameter as for :class:`ASMC`."""

    name: ClassVar[str] = "asmc-integral"
    surface: Literal["first-order", "integral"] = "integral"
    compensation: Literal["measured", "desired"] = "desired"
    couple_theta23: bool = True


class ASMCFixed(ASMC):
    """ASMC ablation: adaptation off, estimates fixed at the nominal values."""

    name: ClassVar[str] = "asmc-fixed"
    adapt: bool = False
