"""LegController3: the Python side of LegController3.fmu, the FMI 3.0 co-simulation FMU.

The FMI 3.0 interface is C: binaries/x86_64-linux/LegController3.so
(fmu_src/loader/lc_fmi3.c) maps the fmi3 functions, the array variables and their value
references onto the FMI 2.0 loader compiled into the same binary, which runs this module
through pythonfmu's binary as it runs LegController.fmu.  So the model is the FMI 2.0
adapter (leg_controller_fmu.py over lc_core) itself, with its statuses, its checks and its
FMU state; only its names are this FMU's own: pythonfmu imports an FMU's script by file
name in one interpreter, so this FMU's bundled modules are private to it
(_LegController3_<hash>_leg_controller_fmu, ..._fmu_base, ..._lc_core: fmu_base.py) and a
LegController.fmu in the same process never shares them.
"""

import importlib

# leg_controller_fmu.py, bundled beside this module as <prefix>_leg_controller_fmu.py (this one
# is <prefix>_leg_controller3_fmu; pythonfmu puts resources/ on sys.path, and the build stages
# the same layout)
_adapter = importlib.import_module(__name__[:-len("_leg_controller3_fmu")] + "_leg_controller_fmu")
# pythonfmu 0.7's binary executes this file again at every fmi2Instantiate (its findClass, in
# this module's namespace) and then releases a reference to the namespace that it never took
# (PyModule_GetDict's is borrowed).  The FMI 2.0 adapter's namespace outlives that through the
# many functions of each execution that its instances keep; this file defines almost none, so
# each execution keeps one reference to balance it (without it the third instance in a Python
# host finds the namespace freed: "[ctor] findClass AttributeError").
_adapter.__dict__.setdefault("_pythonfmu_namespace_refs", []).append(globals())


class LegController3(_adapter.LegController):
    """The leg controller of LegController3.fmu (MODEL_NAME LegController3, from the module's
    name): its FMU states are LegController3's, refused by LegController and vice versa."""
