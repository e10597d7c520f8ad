"""FMU3Bank: the four leg controllers as LegController3.fmu instances (FMI 3.0 co-simulation)
through fmpy's FMI 3 API, for `cosim walk --fmi 3`.

The bank of cosim/masters/banks.py with FMI 3.0 calls: the inputs theta and dtheta and the
output tau are Float64 arrays (one value reference, three values), fmi3EnterInitializationMode
takes the start time, fmi3DoStep reports its own flags.  The model behind the interface is the
one of LegController.fmu (docs/fmu-in-other-tools.md, "FMI 3.0"), so the walk's figures equal
the FMI 2.0 walk's (tests/test_fmi3.py).
"""

from __future__ import annotations

import ctypes
import math
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from cosim.masters.banks import ControllerError, FMUBank
from cosim.thirdparty import fmi_function
from lc_core.interface import COORDINATION_INPUTS, FMI_STATUS_LABELS, LEG_INPUTS, STEP_OUTPUTS


def _variables(names: Sequence[str]) -> list[str]:
    """FMI 3.0 variable names of FMI 2.0 scalar names, each once, in order: theta[1] -> theta."""
    out = []
    for n in names:
        v = re.sub(r"\[\d+\]$", "", n)
        if v not in out:
            out.append(v)
    return out


class FMU3Bank(FMUBank):
    """Four (or any number of) LegController3 instances loaded by fmpy from one extraction."""

    BUILD_HINT = "python build_fmu.py --fmi 3"
    TMP_PREFIX = "lc_fmu3_"

    def _check_model(self, fmu_path: Path) -> None:
        if self.md.fmiVersion != "3.0":
            raise ValueError(f"{fmu_path} is an FMI {self.md.fmiVersion} FMU, not FMI 3.0")
        self.size = {v.name: (int(v.dimensions[0].start) if v.dimensions else 1) for v in self.md.modelVariables}

    def _instantiate(self, leg: str) -> Any:
        fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=leg)
        fmu.instantiate(loggingOn=True, logMessage=self._make_logger(leg))
        return fmu

    def _make_buffers(self) -> None:
        self._in = self._buffers(LEG_INPUTS)
        self._out = self._buffers(STEP_OUTPUTS)
        self._cm = self._buffers(COORDINATION_INPUTS)
        self._st_vr = (ctypes.c_uint32 * 1)(self.vr["stance"])
        self._st_val = (ctypes.c_bool * 1)()
        self._flags = [ctypes.c_bool() for _ in range(3)]
        self._last = ctypes.c_double()

    def _buffers(self, names: Sequence[str]) -> tuple[Any, int, Any, int]:
        """(value references, their count, values buffer, value count) for FMI 2.0 scalar names
        that fill whole FMI 3.0 variables in order."""
        variables = _variables(names)
        n = sum(self.size[v] for v in variables)
        if n != len(names):
            raise ValueError(f"{names} do not fill the FMI 3.0 variables {variables}")
        return ((ctypes.c_uint32 * len(variables))(*[self.vr[v] for v in variables]), len(variables),
                (ctypes.c_double * n)(), n)

    def _make_logger(self, leg: str) -> Callable[[Any, int, bytes, bytes], None]:
        """A logMessage callback keeping this leg's warnings and errors (the last 50)."""
        store = self.messages[leg]

        def log(env: Any, status: int, category: bytes, message: bytes) -> None:
            if status >= 1:
                store.append(f"[{FMI_STATUS_LABELS[min(status, 4)]}] {message.decode('utf-8', 'replace')}")
                del store[:-50]

        self._callbacks[leg] = log
        return log

    def _values(self, params: Mapping[str, Any]) -> dict[str, list]:
        """{FMI 3.0 variable: values} of {FMI 2.0 scalar name: value} (every element given)."""
        out: dict[str, list] = {}
        for name, value in params.items():
            m = re.fullmatch(r"(.+)\[(\d+)\]", name)
            v, j = (m.group(1), int(m.group(2)) - 1) if m else (name, 0)
            out.setdefault(v, [None] * self.size[v])[j] = value
        missing = [v for v, vals in out.items() if None in vals]
        if missing:
            raise ValueError(f"the parameters give only some elements of {missing}")
        return out

    def initialize(self, t0: float, inputs: Sequence[Sequence[float]]) -> None:
        """Set parameters and the initial inputs, run initialization (outputs valid after)."""
        self.t = t0
        for i, fmu in enumerate(self.fmus):
            leg = self.legs[i]
            try:
                fmu.enterInitializationMode(startTime=t0)
                for name, vals in self._values(self._params[leg]).items():
                    if self.types[name] == "Boolean":
                        fmu.setBoolean([self.vr[name]], [bool(x) for x in vals])
                    else:
                        fmu.setFloat64([self.vr[name]], [float(x) for x in vals])
                vr, nvr, val, n = self._in
                val[:] = list(inputs[i])
                fmu.setFloat64(list(vr), list(val))
                fmu.exitInitializationMode()
                self.stance[i] = fmu.getBoolean([self.vr["stance"]])[0]
                self.phi[i] = fmu.getFloat64([self.vr["phi"]])[0]
            except FMICallException as e:
                self._fail(i, t0, "initialization", e)
        self._phi_AEP = [2.0 * math.pi * (1.0 - self._params[leg]["beta"]) for leg in self.legs]
        self._raw()
        self._stepped = False

    def _raw(self) -> None:
        self._set = [fmi_function(f, "fmi3SetFloat64") for f in self.fmus]
        self._get = [fmi_function(f, "fmi3GetFloat64") for f in self.fmus]
        self._get_bool = [fmi_function(f, "fmi3GetBoolean") for f in self.fmus]
        self._do_step = [fmi_function(f, "fmi3DoStep") for f in self.fmus]
        self._comp = [f.component for f in self.fmus]

    def _call(self, i: int, what: str, fn: Any, *args: Any) -> None:
        st = fn(self._comp[i], *args)
        if st > 1:
            self._fail(i, self.t, what, RuntimeError(f"{what} returned status {st}"))

    def exchange(self, i: int, inputs: Sequence[float]) -> tuple[float, float, float]:
        """As FMUBank.exchange, with FMI 3.0 calls."""
        vr, nvr, val, n = self._in
        val[0], val[1], val[2], val[3], val[4], val[5], val[6] = inputs
        self._call(i, "fmi3SetFloat64", self._set[i], vr, nvr, val, n)
        vr, nvr, out, n = self._out
        self._call(i, "fmi3GetFloat64", self._get[i], vr, nvr, out, n)
        phi = out[3]
        self.phi[i] = phi
        if self._stepped:       # as FMUBank.exchange (checked by check_stance)
            self.stance[i] = phi > self._phi_AEP[i]
        return out[0], out[1], out[2]

    def set_coordination(self, omega_mod: Sequence[float], chi_mod: Sequence[float]) -> None:
        """As FMUBank.set_coordination, with FMI 3.0 calls."""
        vr, nvr, val, n = self._cm
        for i in range(len(self.fmus)):
            val[0], val[1] = omega_mod[i], chi_mod[i]
            self._call(i, "fmi3SetFloat64", self._set[i], vr, nvr, val, n)

    def check_stance(self) -> None:
        """As FMUBank.check_stance, with FMI 3.0 calls."""
        for i in range(len(self.fmus)):
            self._call(i, "fmi3GetBoolean", self._get_bool[i], self._st_vr, 1, self._st_val, 1)
            if bool(self._st_val[0]) != self.stance[i]:
                raise ControllerError(f"leg {self.legs[i]} at t = {self.t:.4f} s: stance output "
                                      f"{bool(self._st_val[0])} disagrees with phase {self.phi[i]:.6f} rad")

    def step(self, t: float, h: float) -> None:
        """Every leg's fmi3DoStep over [t, t + h]."""
        event, terminate, early = (ctypes.byref(f) for f in self._flags)
        for i in range(len(self.fmus)):
            st = self._do_step[i](self._comp[i], t, h, True, event, terminate, early, ctypes.byref(self._last))
            if st > 1:
                self._fail(i, t, "doStep", RuntimeError(f"fmi3DoStep returned status {st}"))
        self._stepped = True
        self.t = t + h
