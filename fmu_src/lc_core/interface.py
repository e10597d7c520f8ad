"""The one definition of the co-simulation's interface: the legs and the leg controller's
input and output names (FMU variable names), and its parameter defaults.

Everything else (the master, the banks, the builders, the FMU adapters, the benchmarks,
the tests) imports these names from here; stdlib only, bundled into every FMU with lc_core.

Leg names: L/R = left/right, F/H = fore/hind.  The order is the order of every per-leg
list in the project (plant outputs, controller banks, records).
"""

from .params import DEFAULTS as PARAMETER_DEFAULTS  # noqa: F401  (re-exported)
from .params import PARAMETERS  # noqa: F401

LEGS = ("LF", "RF", "LH", "RH")

# The leg controller's Real inputs, in the order the master sets them at every step:
# the foot force sensor, then the joint states (Section 4.4, eq. 4.12).
LEG_INPUTS = ("f_n", "theta[1]", "theta[2]", "theta[3]", "dtheta[1]", "dtheta[2]", "dtheta[3]")
# The inputs set by a coordination mechanism (eq. 4.3 and Section 4.4.3); 0 when unconnected.
COORDINATION_INPUTS = ("omega_mod", "chi_mod")
INPUT_NAMES = LEG_INPUTS + COORDINATION_INPUTS

TAU_NAMES = ("tau[1]", "tau[2]", "tau[3]")
# The Real outputs the master reads at every step (torques, then the phase).
STEP_OUTPUTS = TAU_NAMES + ("phi",)
REFERENCE_OUTPUTS = ("r_ref[1]", "r_ref[2]", "v_ref[1]", "v_ref[2]",
                     "theta_ref[1]", "theta_ref[2]", "theta_ref[3]",
                     "dtheta_ref[1]", "dtheta_ref[2]", "dtheta_ref[3]")
REAL_OUTPUTS = STEP_OUTPUTS + REFERENCE_OUTPUTS
BOOLEAN_OUTPUTS = ("stance",)

# The coordination component (lc_core/coordination.py, Coordination.fmu): per leg, its
# inputs are the leg controllers' outputs and its outputs the controllers' inputs.
COORDINATION_LEG_INPUTS = ("stance", "phi")
COORDINATION_LEG_OUTPUTS = COORDINATION_INPUTS

# The FMI status names by value: fmi2Status 0..5 (fmi3Status has the first five), as FMU
# messages are labelled by the hosts (cosim.masters.banks, cosim.masters.banks3, cosim.masters.ssp.fmpy_loop).
FMI_STATUS_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")
