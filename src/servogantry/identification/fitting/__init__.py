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
  response against eqs. (1), (4)-(6) for ``beta0`` and ``beta1``.
"""

from servogantry.identification.fitting.dynamic import fit_dynamic
from servogantry.identification.fitting.least_squares import least_squares_fit
from servogantry.identification.fitting.parameter_files import (
    parameter_file,
    read_parameter_file,
    write_parameter_file,
)
from servogantry.identification.fitting.plant import fit_plant
from servogantry.identification.fitting.report import (
    CONFIDENCE,
    Estimate,
    FitReport,
    IdentifiabilityWarning,
)
from servogantry.identification.fitting.static import fit_static, steady_state_levels

#: The fit for each experiment name.
FITS = {"plant": fit_plant, "static": fit_static, "dynamic": fit_dynamic}

__all__ = [
    "CONFIDENCE",
    "FITS",
    "Estimate",
    "FitReport",
    "IdentifiabilityWarning",
    "fit_dynamic",
    "fit_plant",
    "fit_static",
    "least_squares_fit",
    "parameter_file",
    "read_parameter_file",
    "steady_state_levels",
    "write_parameter_file",
]
