"""The virtual stages of the identification tests (true parameters, the reference).

In a module of its own (not conftest.py) so that test files can import it by
a name no other test folder uses.
"""

from __future__ import annotations

from servogantry import Axis, LuGre, Stribeck

#: The default stage of docs/scenarios.md.
AXIS = Axis()
LUGRE = LuGre()
#: The same with viscous friction (the reference behaviours of docs/scenarios.md), so that the
#: viscous coefficient C + sigma2 = 0.8 N s/m is not just the plant's C.
VISCOUS = LuGre(sigma2=0.4)
#: A static Stribeck model with the same steady-state curve as VISCOUS.
STRIBECK = Stribeck(Fc=VISCOUS.Fc, Fs=VISCOUS.Fs, vs=VISCOUS.vs, sigma2=VISCOUS.sigma2)
