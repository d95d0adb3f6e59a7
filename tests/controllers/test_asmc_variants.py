"""Named ASMC configurations: the same kernel as ASMC with other defaults."""

from __future__ import annotations

import numpy as np

import servogantry as sg
from servogantry.controllers import ASMC, CONTROLLERS, ASMCIntegral


def test_asmc_integral_is_the_asmc_with_the_recommended_options():
    short = {"duration": 0.3}
    named = sg.simulate(ASMCIntegral(), **short)
    spelled = sg.simulate(ASMC(surface="integral", compensation="desired", couple_theta23=True),
                          **short)  # fmt: skip
    np.testing.assert_array_equal(named.signals, spelled.signals)
    assert CONTROLLERS["asmc-integral"] is ASMCIntegral
    # the paper's law stays the default of asmc
    paper = ASMC()
    assert (paper.surface, paper.compensation, paper.couple_theta23) == (
        "first-order", "measured", False)  # fmt: skip
    # each option may still be set
    assert ASMCIntegral(surface="first-order").surface == "first-order"
