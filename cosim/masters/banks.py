"""The four leg controllers as the master sees them: a bank with one interface and
two implementations.

- FMUBank: the shipped configuration, four instances of LegController.fmu via fmpy.
- DirectBank: the same controller cores called in-process, without FMI (for the
  benchmarks and for checking that the FMI boundary does not change the results).

Per communication point the master calls, for each leg i:
    tau = bank.exchange(i, inputs)   # set f_n, theta, dtheta; read tau (feedthrough)
then bank.step(t, h) once for all legs.  bank.phi[i] and bank.stance[i] hold the
outputs read at the last exchange.

With the coordination (scenario coordination.enabled), between the exchange and the step:
    omega_mod, chi_mod = coordination.exchange(bank.stance, bank.phi)   # feedthrough
    bank.set_coordination(omega_mod, chi_mod)    # the controllers' inputs for doStep(t_k)
and coordination.step(t, h) after bank.step.  Two implementations here too:
FMUCoordination (Coordination.fmu via fmpy, raw ctypes calls) and DirectCoordination
(lc_core.coordination in-process); they give the same floats.
"""

from __future__ import annotations

import ctypes
import gc
import shutil
import struct
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from cosim.thirdparty import fmi_function
from lc_core import LegController
from lc_core.coordination import Coordination
from lc_core.interface import (
    COORDINATION_INPUTS,
    COORDINATION_LEG_INPUTS,
    COORDINATION_LEG_OUTPUTS,
    FMI_STATUS_LABELS,
    LEG_INPUTS,
    STEP_OUTPUTS,
)
from lc_core.oscillator import phi_AEP


class ControllerError(RuntimeError):
    """A controller failed; the message names the leg, the time and the FMU's message."""


def logger_callbacks(messages: dict[str, list[str]]) -> fmi2CallbackFunctions:
    """fmi2CallbackFunctions whose logger keeps each instance's warnings and errors (the last
    50) in messages[instance name] (see FMUBank._make_callbacks); the caller keeps them alive."""
    def log(env: Any, name: bytes | None, status: int, category: bytes, message: bytes) -> None:
        if status >= 1:  # warnings and worse; events (status OK) are not kept
            store = messages.setdefault(name.decode("utf-8", "replace") if name else "?", [])
            store.append(f"[{FMI_STATUS_LABELS[status]}] {message.decode('utf-8', 'replace')}")
            del store[:-50]

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(log)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


def bare_function(fmu: Any, name: str) -> Any:
    """fmu's FMI function `name` as a ctypes function without pointer argtypes (restype int):
    called with ctypes objects (c_void_p, arrays, c_size_t) it skips ctypes' per-argument
    conversion of fmpy's prototypes, which costs about as much as the loader's whole call.
    fmi2DoStep keeps its scalar argtypes (Python floats to doubles).  The call keeps the GIL
    (PYFUNCTYPE): the FMU runs its Python model in this interpreter and takes the GIL at
    once (PyGILState_Ensure) instead of after a hand-over in each direction."""
    address = ctypes.cast(fmi_function(fmu, name), ctypes.c_void_p).value
    if address is None:
        raise RuntimeError(f"the FMU's {name} is a null pointer")
    if name == "fmi2DoStep":
        return ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                 ctypes.c_int)(address)
    return ctypes.PYFUNCTYPE(ctypes.c_int)(address)


def release_freed_instances() -> None:
    """Collect the freed FMU instances now: a pythonfmu slave object is part of reference
    cycles (its getters close over it), so after fmi2FreeInstance the plant's PyBullet client
    is released only when the cyclic garbage collector next runs, not at the end of the walk."""
    gc.collect()


class FMUBank:
    """Four (or any number of) LegController instances loaded by fmpy from one extraction.

    The FMI version's own parts are hooks (cosim/masters/banks3.py's FMU3Bank overrides
    them): BUILD_HINT and TMP_PREFIX, _check_model, _instantiate and _make_buffers."""

    BUILD_HINT = "python build_fmu.py"
    TMP_PREFIX = "lc_fmu_"

    def __init__(self, fmu_path: str | Path, legs: Sequence[str], params: Mapping[str, Mapping[str, Any]],
                 unzipdir: str | None = None) -> None:
        self.legs = tuple(legs)
        fmu_path = Path(fmu_path)
        if not fmu_path.is_file():
            raise FileNotFoundError(f"FMU {fmu_path} does not exist (build it with: {self.BUILD_HINT})")
        self.md = read_model_description(str(fmu_path))
        self._check_model(fmu_path)
        self._own_dir = unzipdir is None
        self.unzipdir = unzipdir or extract(str(fmu_path), tempfile.mkdtemp(prefix=self.TMP_PREFIX))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages: dict[str, list[str]] = {leg: [] for leg in self.legs}
        self._callbacks: dict[str, Any] = {}
        self.fmus: list[Any] = []
        for leg in self.legs:
            self.fmus.append(self._instantiate(leg))
        self._params = params
        n = len(self.legs)
        self.phi: list[float] = [0.0] * n
        self.stance: list[bool] = [False] * n
        self._make_buffers()
        self.t = 0.0

    def _check_model(self, fmu_path: Path) -> None:
        """Reject a model description this bank cannot drive (none for FMI 2.0)."""

    def _instantiate(self, leg: str) -> Any:
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=leg)
        fmu.instantiate(loggingOn=True, callbacks=self._make_callbacks(leg))
        return fmu

    def _make_buffers(self) -> None:
        """Preallocated ctypes buffers: one set per call kind."""
        self._in_vr = (ctypes.c_uint * len(LEG_INPUTS))(*[self.vr[k] for k in LEG_INPUTS])
        self._in_val = (ctypes.c_double * len(LEG_INPUTS))()
        self._pack_in = struct.Struct(f"{len(LEG_INPUTS)}d").pack_into
        self._out_vr = (ctypes.c_uint * len(STEP_OUTPUTS))(*[self.vr[k] for k in STEP_OUTPUTS])
        self._out_val = (ctypes.c_double * len(STEP_OUTPUTS))()
        self._unpack_out = struct.Struct(f"{len(STEP_OUTPUTS)}d").unpack_from
        self._st_vr: Any = (ctypes.c_uint * 1)(self.vr["stance"])       # (Any: FMU3Bank's are FMI 3.0 types)
        self._st_val: Any = (ctypes.c_int * 1)()
        self._cm_vr = (ctypes.c_uint * 2)(*[self.vr[k] for k in COORDINATION_INPUTS])
        self._cm_val = (ctypes.c_double * 2)()

    def _make_callbacks(self, leg: str) -> fmi2CallbackFunctions:
        """Callbacks whose logger files each message under the instance that sent it.

        fmpy's logger proxy (fmpy.logging.addLoggerProxy, which formats printf-style
        messages) is deliberately not used: it keeps ONE process-wide pointer to the last
        Python logger it was given, so every instance's messages would go to that logger,
        and once this bank is gone any other FMU using fmpy's default callbacks would call
        a freed callback.  The FMI logger is variadic; the message is taken as it is (this
        FMU's messages carry no printf arguments)."""
        cb = self._callbacks[leg] = logger_callbacks(self.messages)
        return cb

    def _fail(self, i: int, t: float, what: str, exc: Exception) -> NoReturn:
        leg = self.legs[i]
        msgs = [m for m in self.messages[leg] if "ERROR" in m or "FATAL" in m or "DISCARD" in m]
        detail = msgs[-1] if msgs else str(exc)
        raise ControllerError(f"FMU error in leg {leg} at t = {t:.4f} s during {what}: {detail}") from exc

    def initialize(self, t0: float, inputs: Sequence[Sequence[float]]) -> None:
        """Set parameters and the initial inputs (per leg f_n, theta1..3, dtheta1..3), run
        initialization (outputs valid after)."""
        self.t = t0
        for i, fmu in enumerate(self.fmus):
            leg = self.legs[i]
            try:
                fmu.setupExperiment(startTime=t0)
                fmu.enterInitializationMode()
                reals = {k: v for k, v in self._params[leg].items() if self.types[k] == "Real"}
                bools = {k: v for k, v in self._params[leg].items() if self.types[k] == "Boolean"}
                fmu.setReal([self.vr[k] for k in reals], list(reals.values()))
                fmu.setBoolean([self.vr[k] for k in bools], list(bools.values()))
                fmu.setReal([self.vr[k] for k in LEG_INPUTS], list(inputs[i]))
                fmu.exitInitializationMode()
                self.stance[i] = fmu.getBoolean([self.vr["stance"]])[0]
                self.phi[i] = fmu.getReal([self.vr["phi"]])[0]
            except FMICallException as e:
                self._fail(i, t0, "initialization", e)
        self._phi_AEP = [phi_AEP(self._params[leg]["beta"]) for leg in self.legs]
        self._raw()
        self._stepped = False   # before the first doStep the phase rule does not apply

    def _raw(self) -> None:
        """The FMUs' FMI functions as plain ctypes calls, status checked here (fmpy's own
        wrappers add a Python call layer per FMI call: this is the per-step hot path)."""
        self._set_real = [bare_function(f, "fmi2SetReal") for f in self.fmus]
        self._get_real = [bare_function(f, "fmi2GetReal") for f in self.fmus]
        self._get_boolean = [bare_function(f, "fmi2GetBoolean") for f in self.fmus]
        self._do_step = [bare_function(f, "fmi2DoStep") for f in self.fmus]
        self._comp = [ctypes.c_void_p(f.component) for f in self.fmus]
        self._n_in, self._n_out = ctypes.c_size_t(len(LEG_INPUTS)), ctypes.c_size_t(len(STEP_OUTPUTS))
        self._n1, self._n2 = ctypes.c_size_t(1), ctypes.c_size_t(2)

    def exchange(self, i: int, inputs: Sequence[float]) -> tuple[float, float, float]:
        """Set leg i's inputs (f_n, theta1..3, dtheta1..3), read its torques (feedthrough) and phase."""
        val = self._in_val
        self._pack_in(val, 0, *inputs)
        c = self._comp[i]
        st = self._set_real[i](c, self._in_vr, self._n_in, val)
        if st > 1:
            self._fail(i, self.t, "fmi2SetReal", RuntimeError(f"fmi2SetReal returned status {st}"))
        out = self._out_val
        st = self._get_real[i](c, self._out_vr, self._n_out, out)
        if st > 1:
            self._fail(i, self.t, "fmi2GetReal", RuntimeError(f"fmi2GetReal returned status {st}"))
        tau1, tau2, tau3, phi = self._unpack_out(out)
        self.phi[i] = phi
        # stance from the phase: after any doStep the phase lies in [0, phi_AEP] in swing
        # and in (phi_AEP, 2 pi] in stance (eqs. 4.3, 4.7); check_stance() verifies this
        # against the FMU's `stance` output at every recorded sample
        if self._stepped:
            self.stance[i] = phi > self._phi_AEP[i]
        return tau1, tau2, tau3

    def set_coordination(self, omega_mod: Sequence[float], chi_mod: Sequence[float]) -> None:
        """Set every leg's omega_mod and chi_mod inputs (per-leg sequences in self.legs order)."""
        val = self._cm_val
        for i in range(len(self.fmus)):
            val[0], val[1] = omega_mod[i], chi_mod[i]
            st = self._set_real[i](self._comp[i], self._cm_vr, self._n2, val)
            if st > 1:
                self._fail(i, self.t, "fmi2SetReal", RuntimeError(f"fmi2SetReal returned status {st}"))

    def check_stance(self) -> None:
        """Read each FMU's `stance` output and check it against the phase-derived value."""
        for i in range(len(self.fmus)):
            st = self._get_boolean[i](self._comp[i], self._st_vr, self._n1, self._st_val)
            if st > 1:
                self._fail(i, self.t, "fmi2GetBoolean", RuntimeError(f"fmi2GetBoolean returned status {st}"))
            if bool(self._st_val[0]) != self.stance[i]:
                raise ControllerError(f"leg {self.legs[i]} at t = {self.t:.4f} s: stance output "
                                      f"{bool(self._st_val[0])} disagrees with phase {self.phi[i]:.6f} rad")

    def step(self, t: float, h: float) -> None:
        """Every leg's doStep over [t, t + h]."""
        for i in range(len(self.fmus)):
            st = self._do_step[i](self._comp[i], t, h, 1)
            if st > 1:
                self._fail(i, t, "doStep", RuntimeError(f"fmi2DoStep returned status {st}"))
        self._stepped = True
        self.t = t + h

    def close(self) -> None:
        """Terminate and free the instances, remove an extraction of the bank's own."""
        for fmu in self.fmus:
            try:
                fmu.terminate()
            except Exception:
                pass
            try:
                fmu.freeInstance()
            except Exception:
                pass
        self.fmus = []
        if self._own_dir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)


class DirectBank:
    """The same controller cores called in-process (no FMI)."""

    def __init__(self, legs: Sequence[str], params: Mapping[str, Mapping[str, Any]]) -> None:
        self.legs = tuple(legs)
        self.cores = [LegController(params[leg]) for leg in self.legs]
        self.phi: list[float] = [0.0] * len(self.legs)
        self.stance: list[bool] = [False] * len(self.legs)
        self.t = 0.0

    def initialize(self, t0: float, inputs: Sequence[Sequence[float]]) -> None:
        """As FMUBank.initialize."""
        self.t = t0
        for core, inp in zip(self.cores, inputs):
            core.set_inputs(f_n=inp[0], theta=inp[1:4], dtheta=inp[4:7])
            core.reset(t0)
            core.events.clear()

    def exchange(self, i: int, inputs: Sequence[float]) -> tuple[float, float, float]:
        """As FMUBank.exchange."""
        core = self.cores[i]
        try:
            core.set_leg_inputs(inputs)
        except ValueError as e:
            raise ControllerError(f"controller error in leg {self.legs[i]} at t = {self.t:.4f} s: {e}") from e
        self.phi[i] = core.phi
        self.stance[i] = core.stance
        return core.get_action()

    def set_coordination(self, omega_mod: Sequence[float], chi_mod: Sequence[float]) -> None:
        """As FMUBank.set_coordination."""
        for i, core in enumerate(self.cores):
            try:
                core.set_inputs(omega_mod=omega_mod[i], chi_mod=chi_mod[i])
            except ValueError as e:
                raise ControllerError(f"controller error in leg {self.legs[i]} at t = {self.t:.4f} s: {e}") from e

    def check_stance(self) -> None:
        """Nothing to check: the core's stance is the one read."""

    def step(self, t: float, h: float) -> None:
        """Every core's step over [t, t + h]."""
        for i, core in enumerate(self.cores):
            try:
                core.step(t, h)
            except ValueError as e:
                raise ControllerError(f"controller error in leg {self.legs[i]} at t = {t:.4f} s: {e}") from e
            core.events.clear()
        self.t = t + h

    def close(self) -> None:
        """Nothing to release."""


# ---------------------------------------------------------------------- the coordination
class FMUCoordination:
    """One Coordination.fmu instance via fmpy (its outputs are direct feedthrough of the legs'
    stance and phase: set, then read, at every communication point)."""

    def __init__(self, fmu_path: str | Path, legs: Sequence[str], params: Mapping[str, Any],
                 unzipdir: str | None = None) -> None:
        self.legs = tuple(legs)
        fmu_path = Path(fmu_path)
        if not fmu_path.is_file():
            raise FileNotFoundError(f"FMU {fmu_path} does not exist (build it with: python build_fmu.py "
                                    "--coordination)")
        self.md = read_model_description(str(fmu_path))
        self._own_dir = unzipdir is None
        self.unzipdir = unzipdir or extract(str(fmu_path), tempfile.mkdtemp(prefix="lc_coord_"))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages: dict[str, list[str]] = {}
        self._params = dict(params)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="coordination")
        self._callbacks = logger_callbacks(self.messages)     # (kept alive with the instance)
        self.fmu.instantiate(loggingOn=True, callbacks=self._callbacks)
        stance_name, phi_name = COORDINATION_LEG_INPUTS
        n = len(self.legs)
        self._st_vr = (ctypes.c_uint * n)(*[self.vr[f"{leg}.{stance_name}"] for leg in self.legs])
        self._st_val = (ctypes.c_int * n)()
        self._phi_vr = (ctypes.c_uint * n)(*[self.vr[f"{leg}.{phi_name}"] for leg in self.legs])
        self._phi_val = (ctypes.c_double * n)()
        # outputs in (leg, COORDINATION_LEG_OUTPUTS) order: omega_mod, chi_mod of each leg
        self._out_vr = (ctypes.c_uint * (2 * n))(*[self.vr[f"{leg}.{o}"] for leg in self.legs
                                                   for o in COORDINATION_LEG_OUTPUTS])
        self._out_val = (ctypes.c_double * (2 * n))()
        self.omega_mod: list[float] = [0.0] * n
        self.chi_mod: list[float] = [0.0] * n
        self.t = 0.0

    def _fail(self, t: float, what: str, exc: Exception) -> NoReturn:
        msgs = [m for m in self.messages.get("coordination", []) if "ERROR" in m or "FATAL" in m or "DISCARD" in m]
        raise ControllerError(f"FMU error in the coordination at t = {t:.4f} s during {what}: "
                              f"{msgs[-1] if msgs else exc}") from exc

    def initialize(self, t0: float, stance: Sequence[bool], phi: Sequence[float]) -> tuple[list[float], list[float]]:
        """Parameters, the legs' initial stance and phase; returns the initial outputs."""
        self.t = t0
        fmu = self.fmu
        try:
            fmu.setupExperiment(startTime=t0)
            fmu.enterInitializationMode()
            for name, v in self._params.items():
                if self.types[name] == "Boolean":
                    fmu.setBoolean([self.vr[name]], [bool(v)])
                else:
                    fmu.setReal([self.vr[name]], [float(v)])
            fmu.exitInitializationMode()
        except FMICallException as e:
            self._fail(t0, "initialization", e)
        self._set_bool, self._set_real = bare_function(fmu, "fmi2SetBoolean"), bare_function(fmu, "fmi2SetReal")
        self._get_real, self._do_step = bare_function(fmu, "fmi2GetReal"), bare_function(fmu, "fmi2DoStep")
        self._comp = ctypes.c_void_p(fmu.component)
        self._n, self._n2 = ctypes.c_size_t(len(self.legs)), ctypes.c_size_t(2 * len(self.legs))
        return self.exchange(stance, phi)

    def exchange(self, stance: Sequence[bool], phi: Sequence[float]) -> tuple[list[float], list[float]]:
        """Set the legs' stance and phase (per-leg sequences), read (omega_mod, chi_mod) lists."""
        n = len(self.legs)
        sv, pv = self._st_val, self._phi_val
        for i in range(n):
            sv[i] = 1 if stance[i] else 0
            pv[i] = phi[i]
        c = self._comp
        for what, st in (("fmi2SetBoolean", self._set_bool(c, self._st_vr, self._n, sv)),
                         ("fmi2SetReal", self._set_real(c, self._phi_vr, self._n, pv))):
            if st > 1:
                self._fail(self.t, what, RuntimeError(f"{what} returned status {st}"))
        out = self._out_val
        st = self._get_real(c, self._out_vr, self._n2, out)
        if st > 1:
            self._fail(self.t, "fmi2GetReal", RuntimeError(f"fmi2GetReal returned status {st}"))
        self.omega_mod[:] = out[0::2]
        self.chi_mod[:] = out[1::2]
        return self.omega_mod, self.chi_mod

    def step(self, t: float, h: float) -> None:
        """doStep over [t, t + h]."""
        st = self._do_step(self._comp, t, h, 1)
        if st > 1:
            self._fail(t, "doStep", RuntimeError(f"fmi2DoStep returned status {st}"))
        self.t = t + h

    def close(self) -> None:
        """Terminate and free the instance, remove an extraction of its own."""
        try:
            self.fmu.terminate()
        except Exception:
            pass
        try:
            self.fmu.freeInstance()
        except Exception:
            pass
        if self._own_dir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)


class DirectCoordination:
    """The coordination rules (lc_core.coordination) in-process, without FMI."""

    def __init__(self, legs: Sequence[str], params: Mapping[str, Any]) -> None:
        self.legs = tuple(legs)
        self.core = Coordination(params)
        self.omega_mod: list[float] = [0.0] * len(self.legs)
        self.chi_mod: list[float] = [0.0] * len(self.legs)
        self.t = 0.0

    def initialize(self, t0: float, stance: Sequence[bool], phi: Sequence[float]) -> tuple[list[float], list[float]]:
        """As FMUCoordination.initialize."""
        self.t = t0
        return self.exchange(stance, phi)

    def exchange(self, stance: Sequence[bool], phi: Sequence[float]) -> tuple[list[float], list[float]]:
        """As FMUCoordination.exchange."""
        try:
            self.core.set_inputs(stance=dict(zip(self.legs, stance)), phi=dict(zip(self.legs, phi)))
        except ValueError as e:
            raise ControllerError(f"coordination error at t = {self.t:.4f} s: {e}") from e
        omega, chi = self.core.outputs()
        self.omega_mod[:] = [omega[leg] for leg in self.legs]
        self.chi_mod[:] = [chi[leg] for leg in self.legs]
        return self.omega_mod, self.chi_mod

    def step(self, t: float, h: float) -> None:
        """The rules have no state: only the time advances."""
        self.t = t + h

    def close(self) -> None:
        """Nothing to release."""
