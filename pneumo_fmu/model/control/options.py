"""The controller's options: the names a configuration, the CLI and the FMU parameters use.

Each table maps an option's name to its FMU parameter code (the integer the controller FMU
takes for it), or lists the names where the option is no FMU parameter of its own.
"""

__all__ = ["LAWS", "CONTINUOUS_LAWS", "ACCEL_ESTIMATORS", "PRESSURE_LAWS", "DISCRETIZATIONS",
           "DIFFERENTIATORS", "OBSERVERS", "OPTIONS"]

#: convergence law (35)-(36), and three continuous laws beyond the paper (see
#: :data:`CONTINUOUS_LAWS`).
LAWS = {"twisting": 1, "prescribed": 2, "continuous-twisting": 3, "discontinuous-integral": 4,
        "super-twisting": 5}
#: The position laws whose control v1 is a continuous function of time (their gains follow
#: from ``gains.L_y``, a bound on the derivative of the perturbation of (29)).
CONTINUOUS_LAWS = ("continuous-twisting", "discontinuous-integral", "super-twisting")
#: Acceleration estimators: numerical differentiation of the measured velocity (the paper's
#: way) or the nominal model a = F / M from the measured states (exact only on the ideal plant).
ACCEL_ESTIMATORS = ("differentiate", "model")
#: Pressure laws, with their FMU parameter code: first-order sliding mode (33) (the paper's)
#: or the super-twisting algorithm (continuous control).
PRESSURE_LAWS = {"smc": 1, "super-twisting": 2}
#: Discretization of the set-valued sign functions, with their FMU parameter code:
#: explicit (sgn of the current sample, the paper's) or implicit (backward Euler).
DISCRETIZATIONS = {"explicit": 1, "implicit": 2}
#: Estimators of the derivative of the measured velocity, with their FMU parameter code:
#: filtered backward difference (the paper's) or Levant's robust exact differentiator.
DIFFERENTIATORS = {"difference": 1, "levant": 2}
#: State observers, with their FMU parameter code: none (the measurements are used as they
#: are, the paper's) or a high-gain observer on model (3) driven by the known inputs
#: (:func:`model_observer`).
OBSERVERS = {"none": 1, "high-gain": 2}
#: Coefficients lambda_0, ..., lambda_n of Levant's differentiator of order n in the

#: Every option of :class:`~pneumo_fmu.model.control.controller.SlidingModeController` with a
#: table of names, by its name in messages: ``{what: table}``.
OPTIONS = {"law": LAWS, "acceleration estimator": ACCEL_ESTIMATORS, "pressure law": PRESSURE_LAWS,
           "discretization": DISCRETIZATIONS, "differentiator": DIFFERENTIATORS,
           "observer": OBSERVERS}
