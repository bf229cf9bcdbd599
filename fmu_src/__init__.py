"""pythonfmu slave scripts, one per FMU; built by ``pneumo-fmu build`` (see build_fmu.py).

Each slave only declares its variables (from ``pneumo_fmu.fmi.variables``) and calls the library.
"""
