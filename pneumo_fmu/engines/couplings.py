"""The master algorithms that couple the three FMUs (docs/design.md, "Coupling semantics").

``gauss-seidel`` steps the controller on the outputs of the current communication point, then
the plant and the trajectory (the loop of the reference engine); ``jacobi`` steps every FMU on
the values of the previous exchange (one sample of delay in the loop). The one table of the
names: the master, the sweep specifications and the command line read it from here, a module
that imports nothing, so that none of them loads fmpy to know them.
"""

__all__ = ["COUPLINGS"]

#: Names of the master algorithms, the default first.
COUPLINGS = ("gauss-seidel", "jacobi")
