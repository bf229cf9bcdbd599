"""SlidingModeController: static decoupling feedback and sliding-mode laws (33)-(36).

Options beyond the paper (parameters ``pressure_law``, ``discretization``,
``equivalent_control``, ``differentiator``): super-twisting pressure law, implicit
(backward-Euler) sign functions, nominal equivalent control, Levant's differentiator. Their
internal states (super-twisting integral, differentiator estimates) are in the FMU state.

A sampled controller: doStep(t_k, h) samples the inputs set before the call; the outputs
after the call are u_k, to be held over [t_k, t_k + h).
"""

from pneumo_fmu.fmi.parameters import build_controller, controller_gains
from pneumo_fmu.fmi.slave import TableSlave
from pneumo_fmu.fmi.variables import CONTROLLER_VARIABLES, DEFAULT_EXPERIMENTS


class SlidingModeController(TableSlave):
    author = "pneumo-fmu developers"
    description = (
        "Position and pressure sliding-mode controller of an electropneumatic actuator: "
        "first-order or super-twisting pressure law, twisting or prescribed convergence "
        "position law, explicit or implicit sampling"
    )
    VARIABLES = CONTROLLER_VARIABLES
    #: what step passes to the library and update_outputs sets, for the compiled step (tests
    #: compare the two): the measurements, then the references; the outputs
    INPUTS = (("y", "v", "p_P", "p_N"), ("y_d", "v_d", "a_d", "j_d", "p_Pd", "dp_Pd"))
    OUTPUTS = ("u_P", "u_N", "s1", "s1_dot", "s2", "a_est")
    FAST_STEP = ("controller", INPUTS, OUTPUTS, None)

    def build(self, params):
        return build_controller(params, DEFAULT_EXPERIMENTS["SlidingModeController"]["stepSize"])

    def retune(self, params):
        # the gains are tunable: checked and applied from the next sample on
        self.core.set_gains(controller_gains(params))

    def step(self, current_time, step_size):
        self.core.step(
            (self.y, self.v, self.p_P, self.p_N),
            (self.y_d, self.v_d, self.a_d, self.j_d, self.p_Pd, self.dp_Pd),
            step_size,
        )

    def update_outputs(self, time):
        self.u_P, self.u_N, self.s1, self.s1_dot, self.s2, self.a_est = self.core.outputs

    def core_state(self):
        return self.core.get_state()

    def restore_core(self, state):
        self.core.set_state(state)
