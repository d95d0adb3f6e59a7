"""Fitting: plant, static and dynamic friction, with honest uncertainties.

Every fit runs :func:`scipy.optimize.least_squares` and reports, per
parameter, the estimate, its standard error and a 95 % confidence interval
from the Jacobian at the solution, ``cov = s^2 (J^T W J)^-1`` (``W`` the
weights of the robust loss, ``s^2`` the weighted residual variance, inflated
by the integrated autocorrelation of the residuals where samples are
correlated). A parameter is *poorly identifiable*, reported with an
:class:`IdentifiabilityWarning` naming it and marked ``identified=False``,
when

- its 95 % interval is wider than the estimate itself (``high - low >
  |value|``), or
- its Jacobian column is near zero (the data do not depend on it), or
- it ends at a bound of the search.

The three fits (design in docs/identification.md):

- :func:`fit_plant`: ``M y'' + C y' + K y + Fc sign(y') + F0 = K_F K_u u``,
  eq. (1) with a Coulomb and an offset nuisance term, linear in the
  parameters. Position, its derivatives and the force are passed through
  the same Gaussian kernel and its exact derivatives (a state-variable
  filter: the equation holds for the filtered signals), and samples near
  velocity reversals (presliding, Stribeck zone) are left out.
- :func:`fit_static`: mean force on each constant-velocity plateau, with
  the spring force ``K y`` fitted jointly, then the Stribeck curve
  ``F_ss(v) = sign(v) (Fc + (Fs - Fc) exp(-(v/vs)^2)) + c v + F0``
  (eq. (6) and docs/theory.md section 2; ``c = C + sigma2``).
- :func:`fit_dynamic`: simulation-error least squares of the presliding
  response against eqs. (1), (4)-(6) for ``beta0`` and ``beta1``; a record
  beyond break-away or the presliding range is refused (:class:`UnusableFitError`).
- :func:`fit_inverse_dynamics`: ``F - K y = M a + f(v) + F0`` on the
  low-passed, differentiated record, the mass jointly; any motion. It is the
  default start of the static curve fit and of :func:`refine_output_error`,
  which simulates the record (no differentiation) over short segments.

Beyond those rules, a direction the data do not determine (a near-zero
singular value of the column-normalised Jacobian, or a correlation beyond
0.99) marks its parameters NOT IDENTIFIED with their partners named and no
interval; a negative mass, level or viscous coefficient is never identified
(significantly negative: the report is not usable); the split check (the fit
on each half, each direction) marks a parameter UNRELIABLE when the parts
disagree beyond their intervals. :class:`FitReport` says ``usable`` and why
not (``problems``); :attr:`Estimate.status` is ``"identified"``, ``"NOT
IDENTIFIED"`` or ``"UNRELIABLE"``.
"""

from servogantry.identification.fitting.dynamic import fit_dynamic
from servogantry.identification.fitting.inverse_dynamics import fit_inverse_dynamics
from servogantry.identification.fitting.least_squares import least_squares_fit
from servogantry.identification.fitting.output_error import refine_output_error
from servogantry.identification.fitting.parameter_files import (
    parameter_file,
    read_parameter_file,
    write_parameter_file,
)
from servogantry.identification.fitting.plant import fit_plant
from servogantry.identification.fitting.report import (
    CONFIDENCE,
    IDENTIFIED,
    NOT_IDENTIFIED,
    UNRELIABLE,
    Estimate,
    FitReport,
    IdentifiabilityWarning,
    UnusableFitError,
)
from servogantry.identification.fitting.static import fit_static, steady_state_levels

#: The fit for each experiment name.
FITS = {
    "plant": fit_plant,
    "static": fit_static,
    "dynamic": fit_dynamic,
    "inverse": fit_inverse_dynamics,
}

__all__ = [
    "CONFIDENCE",
    "FITS",
    "IDENTIFIED",
    "NOT_IDENTIFIED",
    "UNRELIABLE",
    "Estimate",
    "FitReport",
    "IdentifiabilityWarning",
    "UnusableFitError",
    "fit_dynamic",
    "fit_inverse_dynamics",
    "fit_plant",
    "fit_static",
    "least_squares_fit",
    "parameter_file",
    "read_parameter_file",
    "refine_output_error",
    "steady_state_levels",
    "write_parameter_file",
]
