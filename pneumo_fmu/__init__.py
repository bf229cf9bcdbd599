"""pneumo-fmu: position and pressure sliding-mode control of an electropneumatic actuator.

The library behind the FMUs: bench parameters (:mod:`.params`), servodistributor flow
(:mod:`.valve`), plant model (1) (:mod:`.plant`), reference trajectories (:mod:`.reference`),
the paper's controller (:mod:`.control`), the monolithic reference simulation
(:mod:`.simulation`) and the metrics (:mod:`.metrics`).
"""

__version__ = "0.1.0"
