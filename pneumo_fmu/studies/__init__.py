"""Studies that run many closed loops: the side-by-side comparison (:mod:`.compare`) and
parameter sweeps on Dask (:mod:`.sweep`, with :mod:`.sweep_spec`, :mod:`.sweep_cases`,
:mod:`.sweep_run`, :mod:`.sweep_store`, :mod:`.sweep_report` and :mod:`.sweep_resources`),
the commissioning of a controller on its plant (:mod:`.commission`), and the parameter codec
they and the command line share (:mod:`.codec`: flat names into a configuration).
"""
