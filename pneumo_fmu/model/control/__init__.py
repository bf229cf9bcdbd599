"""The paper's controller: static decoupling feedback, first- and second-order sliding modes.

One concept per module:

- :mod:`.options`: the option tables (laws, pressure laws, discretizations, differentiators,
  observers, acceleration estimators) and their FMU parameter codes;
- :mod:`.feedback`: the nominal model and the decoupling algebra (Lie derivatives (8)-(13),
  the static feedback (25)-(28), the allocation under saturation);
- :mod:`.laws`: the sliding-mode laws, explicit and implicit, and their gain formulas;
- :mod:`.estimators`: Levant's differentiator, the model observer and its friction models;
- :mod:`.switching`: the position and pressure laws as objects, chosen once, each owning its
  gains and integral term;
- :mod:`.estimation`: the estimators as objects (differentiators, model observer, motion
  clock), each owning its state;
- :mod:`.hold`: the rest hold, where the integral actions freeze at rest inside a band;
- :mod:`.controller`: :class:`SlidingModeController`, the sampled controller, and
  :func:`twin_refusal`, which decides where its compiled twin runs;
- :mod:`.tuning`: the gains' sufficient conditions and the bounds they need.

Every public name is re-exported here.
"""

from __future__ import annotations

from .controller import (
    SlidingModeController,
    _controlc,  # noqa: F401  (the compiled twin, None without it)
    twin_refusal,
)
from .estimators import (
    LEVANT_LAMBDAS,
    levant_differentiator,
    lugre_step,
    model_observer,
    observer_friction,
)
from .feedback import (
    ControllerModel,
    Phi_term,
    allocate_saturated,
    alpha_term,
    chamber_volumes,
    decouple,
    det_B,
    feedback_A,
    lie_derivatives,
    sgn,
)
from .hold import RestHoldState, rest_hold
from .laws import (
    CTA_COEFFICIENTS,
    continuous_twisting,
    continuous_twisting_gains,
    discontinuous_integral,
    discontinuous_integral_gains,
    implicit_prescribed_convergence,
    implicit_pressure_law,
    implicit_super_twisting,
    implicit_super_twisting_sigma,
    implicit_twisting,
    prescribed_convergence,
    pressure_law,
    super_twisting,
    super_twisting_gains,
    super_twisting_sigma,
    twisting,
)
from .options import (
    ACCEL_ESTIMATORS,
    CONTINUOUS_LAWS,
    DIFFERENTIATORS,
    DISCRETIZATIONS,
    LAWS,
    OBSERVERS,
    PRESSURE_LAWS,
)
from .tuning import (
    check_gains,
    estimate_bounds,
    estimate_perturbation_rate,
)

__all__ = [
    "LAWS",
    "ACCEL_ESTIMATORS",
    "PRESSURE_LAWS",
    "DISCRETIZATIONS",
    "DIFFERENTIATORS",
    "LEVANT_LAMBDAS",
    "ControllerModel",
    "chamber_volumes",
    "lie_derivatives",
    "alpha_term",
    "Phi_term",
    "feedback_A",
    "decouple",
    "allocate_saturated",
    "lugre_step",
    "det_B",
    "sgn",
    "pressure_law",
    "twisting",
    "prescribed_convergence",
    "super_twisting",
    "super_twisting_gains",
    "implicit_pressure_law",
    "implicit_super_twisting",
    "implicit_twisting",
    "implicit_prescribed_convergence",
    "levant_differentiator",
    "CONTINUOUS_LAWS",
    "CTA_COEFFICIENTS",
    "continuous_twisting",
    "continuous_twisting_gains",
    "discontinuous_integral",
    "discontinuous_integral_gains",
    "super_twisting_sigma",
    "implicit_super_twisting_sigma",
    "OBSERVERS",
    "model_observer",
    "observer_friction",
    "SlidingModeController",
    "twin_refusal",
    "rest_hold",
    "RestHoldState",
    "check_gains",
    "estimate_bounds",
    "estimate_perturbation_rate",
]
