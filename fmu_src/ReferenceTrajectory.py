"""ReferenceTrajectory: C3 position and C1 pressure references with their derivatives.

Continuous-time: after doStep(t, h) the outputs are the values at t + h.
"""

from pneumo_fmu.fmi.parameters import build_trajectory
from pneumo_fmu.fmi.slave import TableSlave
from pneumo_fmu.fmi.variables import TRAJECTORY_VARIABLES
from pneumo_fmu.model.reference import reference


class ReferenceTrajectory(TableSlave):
    author = "pneumo-fmu developers"
    description = "Reference trajectories of the paper's scenarios (tracking, convergence)"
    VARIABLES = TRAJECTORY_VARIABLES
    #: what update_outputs sets, for the compiled step (tests compare the two)
    OUTPUTS = ("y_d", "v_d", "a_d", "j_d", "p_Pd", "dp_Pd")
    FAST_STEP = ("trajectory", (), OUTPUTS, reference)

    def build(self, params):
        return build_trajectory(params)

    def step(self, current_time, step_size):
        pass  # a function of time only: the outputs are evaluated at the end of the step

    def update_outputs(self, time):
        self.y_d, self.v_d, self.a_d, self.j_d, self.p_Pd, self.dp_Pd = reference(time, self.core)
