"""Identification of the plant (eqs. (1)-(2)) and LuGre friction (eqs. (4)-(6)) from data.

Three experiments, each runnable on a real machine (docs/identification.md)
or on the simulator as a virtual experiment, and their fits:

============ ============================= ========================= =================
experiment   excitation                    identifies                fit
============ ============================= ========================= =================
plant        multisine, low-gain PD loop   M, C, K (b, a1, a2)       :func:`fit_plant`
static       constant-velocity plateaus    Fc, Fs, vs, viscous       :func:`fit_static`
dynamic      presliding force steps        beta0 (= sigma0), beta1   :func:`fit_dynamic`
inverse      any motion (sweeps, loops)    M, F0, friction curve     :func:`fit_inverse_dynamics`
============ ============================= ========================= =================

:func:`refine_output_error` refines a friction fit by simulating the record.

Every estimate comes with a 95 % interval; parameters the data do not
determine raise :class:`IdentifiabilityWarning` and are marked not
identified. :func:`write_parameter_file` writes the YAML that
``servogantry run --params`` reads.

Examples
--------
>>> from servogantry.identification import run_static_experiment, fit_static
>>> report = fit_static(run_static_experiment())  # doctest: +SKIP
>>> round(report["Fc"].value, 2)  # doctest: +SKIP
1.0
"""

from typing import TYPE_CHECKING

from servogantry.lazy import lazy_exports

if TYPE_CHECKING:  # the exports: read by type checkers and the docs, imported on first use
    from servogantry.identification.data import (
        COLUMNS,
        OPTIONAL_COLUMNS,
        REQUIRED_COLUMNS,
        DataError,
        DataWarning,
        ExperimentData,
        load_data,
        validate_frame,
    )
    from servogantry.identification.experiments import (
        EXPERIMENT_SENSOR,
        DynamicExperiment,
        Multisine,
        PlantExperiment,
        StaticExperiment,
        VelocitySweep,
        run_dynamic_experiment,
        run_experiment,
        run_plant_experiment,
        run_static_experiment,
        simulate_open_loop,
    )
    from servogantry.identification.figures import plot_fit, save_fit_figure
    from servogantry.identification.fitting import (
        CONFIDENCE,
        FITS,
        IDENTIFIED,
        NOT_IDENTIFIED,
        UNRELIABLE,
        Estimate,
        FitReport,
        IdentifiabilityWarning,
        UnusableFitError,
        fit_dynamic,
        fit_inverse_dynamics,
        fit_plant,
        fit_static,
        least_squares_fit,
        parameter_file,
        read_parameter_file,
        refine_output_error,
        steady_state_levels,
        write_parameter_file,
    )
    from servogantry.identification.validation import (
        ValidationResult,
        fit_percent,
        plot_validation,
        validate_model,
    )

__getattr__, __dir__ = lazy_exports(__name__, __file__)

__all__ = [
    "COLUMNS",
    "CONFIDENCE",
    "EXPERIMENT_SENSOR",
    "FITS",
    "IDENTIFIED",
    "NOT_IDENTIFIED",
    "OPTIONAL_COLUMNS",
    "REQUIRED_COLUMNS",
    "UNRELIABLE",
    "DataError",
    "DataWarning",
    "DynamicExperiment",
    "Estimate",
    "ExperimentData",
    "FitReport",
    "IdentifiabilityWarning",
    "Multisine",
    "PlantExperiment",
    "StaticExperiment",
    "UnusableFitError",
    "ValidationResult",
    "VelocitySweep",
    "fit_dynamic",
    "fit_inverse_dynamics",
    "fit_percent",
    "fit_plant",
    "fit_static",
    "least_squares_fit",
    "load_data",
    "parameter_file",
    "plot_fit",
    "plot_validation",
    "read_parameter_file",
    "refine_output_error",
    "run_dynamic_experiment",
    "run_experiment",
    "run_plant_experiment",
    "run_static_experiment",
    "save_fit_figure",
    "simulate_open_loop",
    "steady_state_levels",
    "validate_frame",
    "validate_model",
    "write_parameter_file",
]
