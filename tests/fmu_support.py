"""The helpers of the LegController FMU's tests through fmpy (tests/test_fmu_*.py; also used by
tests/test_fmu_adapter_*.py, test_params.py and test_properties.py).

The FMU is built once per session (conftest.py).  Each instance (Instance) gets its own logger
callback that collects (status, category, message); the bad-input cases check the
status of the table "FMI statuses" in docs/fmu-in-other-tools.md (the linux64 loader,
fmu_src/loader/lc_loader.c, in front of pythonfmu's binary) and the message.  Any call
that returns fmi2Error puts the instance in the FMI error state, which only fmi2Reset or
fmi2SetFMUstate leave; the teardown (Instance.close) resets such an instance instead of
terminating it.  The fixture `new` (conftest.py) makes instances and frees them after the test.

The instances use a fixed parameter set (SEED, as in tests/core_support.py) wherever a test
depends on parameter values, not the FMU's defaults, which are tuned for the robot and
may change.
"""

import math

from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2True,
    free,
)

from lc_core import kinematics as K

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
# The parameter set of tests/core_support.py (the seed's own trajectory values): beta = 0.75,
# T_sw = 0.25 s, L_str = 0.06 m, H = 0.16 m, dy_AEP = 5 mm, h_tc = 2 cm, l = (70, 80, 50) mm.
SEED = {"beta": 0.75, "T_sw": 0.25, "L_str": 0.06, "H": 0.16, "dy_AEP": 0.005, "h_tc": 0.02,
        "a1": 0.25, "a_td": 0.1, "a_m": 0.2, "a_d": 0.7, "kappa": 0.01, "chi_hat": 10.0,
        "l[1]": 0.07, "l[2]": 0.08, "l[3]": 0.05, "Kp[1]": 6.0, "Kp[2]": 6.0, "Kp[3]": 6.0,
        "Kd[1]": 0.08, "Kd[2]": 0.08, "Kd[3]": 0.08}
TWO_PI = 2.0 * math.pi
L = (0.07, 0.08, 0.05)
from lc_core.interface import REAL_OUTPUTS as OUT_REAL  # noqa: E402


def phi_AEP(beta):
    return TWO_PI * (1.0 - beta)


def theta_at(r):
    return K.inverse(r, (0.0, 0.0), *L)[0]


class Instance:
    """One FMU instance with a message-collecting logger."""

    def __init__(self, unzipdir, md, name="LF", params=None, inputs=None, init=True, start_time=0.0,
                 logging_on=True):
        self.md = md
        self.name = name
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.messages = []

        def logger(component, instance, status, category, message):
            self.messages.append((status, category.decode() if category else None,
                                  message.decode() if message else ""))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # No fmpy.logging.addLoggerProxy here: its native proxy keeps ONE global target,
        # so with several instances every message would go to the last one registered.
        # pythonfmu passes each message as a plain string, so nothing needs formatting.
        self._logger = logger
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=cb, loggingOn=logging_on)
        self.t = start_time
        self.initialized = False     # exitInitializationMode done (and no fmi2Reset since)
        self.recovered_at = 0        # len(messages) at the last fmi2Reset / restore()
        if init:
            self.initialize(params, inputs, start_time)

    def initialize(self, params=None, inputs=None, start_time=0.0):
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**(params or {}))
        self.set(**(inputs or {}))
        self.fmu.exitInitializationMode()
        self.t = start_time
        self.initialized = True

    def reset(self):
        """fmi2Reset (fmpy raises unless it succeeds): back to Instantiated, with the start
        values; it leaves the error state."""
        self.fmu.reset()
        self.initialized = False
        self.recovered_at = len(self.messages)

    def restore(self, state, t):
        """fmi2SetFMUstate with a state taken (at time t) before any error: leaves the error state."""
        self.fmu.setFMUstate(state)
        self.t = t
        self.recovered_at = len(self.messages)

    def in_error_state(self):
        """Every fmi2Error is logged (category logStatusError) and puts the instance in the
        error state (docs/fmu-in-other-tools.md, "FMI statuses"): so the instance is in it iff an
        error was logged since it was created, reset or restored."""
        return any(s >= ERROR for s, _, _ in self.messages[self.recovered_at:])

    def set(self, **values):
        reals = [(self.vr[n], float(v)) for n, v in values.items() if self.type[n] == "Real"]
        bools = [(self.vr[n], bool(v)) for n, v in values.items() if self.type[n] == "Boolean"]
        if reals:
            self.fmu.setReal([r for r, _ in reals], [v for _, v in reals])
        if bools:
            self.fmu.setBoolean([r for r, _ in bools], [v for _, v in bools])

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def stance(self):
        return self.fmu.getBoolean([self.vr["stance"]])[0]

    def outputs(self):
        return tuple(self.get(*OUT_REAL)) + (self.stance(),)

    def step(self, h=1e-3):
        """fmi2DoStep (fmpy raises above fmi2Warning); returns fmi2OK or fmi2Warning, which
        must be fmi2Warning exactly when the step logged a warning."""
        n0 = len(self.messages)
        status = self.fmu.fmi2DoStep(self.fmu.component, self.t, h, fmi2True)
        warned = any(s == WARNING for s, _, _ in self.messages[n0:])
        assert status == (WARNING if warned else OK), (status, self.messages[n0:])
        self.t += h
        return status

    def errors(self):
        return [m for s, _, m in self.messages if s >= ERROR]

    def close(self):
        assert not [m for m in self.messages if m[0] == FATAL], self.messages   # no instance call is fatal
        if self.in_error_state():
            # FMI 2.0 (2.1.3) allows neither fmi2Terminate nor the other lifecycle calls in
            # the error state (the loader returns fmi2Error for them); fmi2Reset is allowed
            # and must succeed (fmpy raises otherwise); fmi2Terminate is then out of order.
            self.reset()
        if self.initialized:
            self.fmu.terminate()
        self.fmu.freeInstance()


def thetas(th, dth=(0.0, 0.0, 0.0)):
    return {"theta[1]": th[0], "theta[2]": th[1], "theta[3]": th[2],
            "dtheta[1]": dth[0], "dtheta[2]": dth[1], "dtheta[3]": dth[2]}


def drive(inst, k):
    """One round of a deterministic closed-loop-like driver: load from the phase, joint
    state = references (from the outputs) plus a small k-dependent error."""
    out = inst.get("phi", "theta_ref[1]", "theta_ref[2]", "theta_ref[3]",
                   "dtheta_ref[1]", "dtheta_ref[2]", "dtheta_ref[3]")
    phi, th, dth = out[0], out[1:4], out[4:7]
    if inst.stance():
        f_n = 25.0 if phi < 5.6 else 2.0
    else:
        f_n = 18.0 if phi > 1.2 else 0.0
    e = [0.002 * math.sin(0.013 * k + j) for j in range(3)]
    inst.set(f_n=f_n, **thetas([a + b for a, b in zip(th, e)], [a - 5 * b for a, b in zip(dth, e)]))
    inst.step(1e-3)
    return inst.outputs()
