"""The shared part of the project's pythonfmu adapters (FMI 2.0 co-simulation).

Every FMU of the project (LegController, QuadrupedPlant, Coordination, and any later one) is
one class on `FmuModel`, which keeps only its variables and its step.  This module holds the
rest, with its parts beside it: model_description.py (`Var`, the rows' helpers and the
modelDescription writer), never_raise.py (the never-raise discipline: no FMI entry point
raises into pythonfmu, an exception is logged as an error and the loader returns fmi2Error)
and loader_values.py (the inputs and outputs the loader keeps in C, one call into Python
per step):

- set/get with their checks (type, causality, finiteness, fixed parameters after
  initialization), the per-step fast paths, and the pending problems that the next doStep
  reports;
- the doStep preamble: pending problems, initialization, a rounding sliver (below 1e-9 s, or
  1e-6 of a fixed step) taken as a no-op with fmi2OK, and for a fixed-step model a whole
  multiple of its step (within relative 1e-9 and the rounding of an accumulated time grid:
  that many steps, the inputs held; any other size is refused with fmi2Discard, the state
  intact);
- the FMU state envelope (model name, version, the common fields) and its JSON bytes.

Statuses: fmi2OK for everything that went as documented, including the seed's documented
readings and clamps, which are logged under "logReadings" with status OK; fmi2Discard for
a refused step with the state intact; fmi2Error for what really went wrong.

Private names.  pythonfmu's binary puts an FMU's resources/ first on sys.path and imports the
adapter by its file name, in one interpreter for every FMU of the process.  So every Python
module an FMU bundles sits in resources/ under a name private to that FMU and that build:
`<prefix>_<name>`, the prefix `_<modelIdentifier>_<hash>` (the hash of the bundled files,
cosim/build/fmus.py): the adapter `<prefix>_leg_controller_fmu.py` (pythonfmu's slave
module), this file `<prefix>_fmu_base.py`, the core `<prefix>_lc_core/`, pythonfmu's run-time
part `<prefix>_pythonfmu/`.  An adapter finds its prefix in its own module name
(`private_prefix`, in each adapter: it must run before this module is found) and imports the
others by name; another FMU, or another build of this one, in the same process has other
names.  In the sources (fmu_src/, the in-process tests) the prefix is `_<modelIdentifier>`;
this module's parts are found by the same rule (`_part`).

Runs unchanged on CPython 3.9-3.13 (no newer syntax or library), as does the rest of the
controller and coordination FMUs' Python code.
"""

import base64
import importlib
import json
import math
import os
import sys
import weakref

# This FMU's prefix (see "Private names"): in an FMU the module is <prefix>_fmu_base
PREFIX = __name__[:-len("_fmu_base")] if __name__.startswith("_") and __name__.endswith("_fmu_base") else None
_HERE = os.path.dirname(os.path.abspath(__file__))
if PREFIX and os.path.isdir(os.path.join(_HERE, PREFIX + "_pythonfmu")):
    _pythonfmu = importlib.import_module(PREFIX + "_pythonfmu")    # the FMU's own copy of pythonfmu
else:
    import pythonfmu as _pythonfmu  # building (pythonfmu's builder needs its own Fmi2Slave), the sources
Fmi2Slave = _pythonfmu.Fmi2Slave
Fmi2Status = _pythonfmu.enums.Fmi2Status


def _part(name):
    """fmu_src/<name>.py, the other parts of this base: <prefix>_<name> beside this module in
    an FMU (and its build), fmu_src.<name> in the sources."""
    package = __name__.rpartition(".")[0]
    return importlib.import_module(f"{PREFIX}_{name}" if PREFIX else f"{package}.{name}" if package else name)


_description = _part("model_description")
_never = _part("never_raise")
_values = _part("loader_values")
# the rows, the writer and the discipline, as the adapters use them (base.parameter, base.ModelError, ...)
Var, parameter, core_parameter = _description.Var, _description.parameter, _description.core_parameter
calculated_parameter, input_var, output = _description.calculated_parameter, _description.input_var, _description.output
LOG_CATEGORIES, UNITS, DISPLAY_UNITS = _description.LOG_CATEGORIES, _description.UNITS, _description.DISPLAY_UNITS
ModelError, never_raises, guarded_inline = _never.ModelError, _never.never_raises, _never.guarded_inline
raised, FMI_NAMES, NONE, NAN_LIST, FALSE = _never.raised, _never.FMI_NAMES, _never.NONE, _never.NAN_LIST, _never.FALSE
PD = _values.PD                          # a formula the loader evaluates in C (LoaderValues.value_outputs)

STEP_RTOL = 1e-9                         # a communication step within this of the fixed step is that step
SLIVER_RTOL = 1e-6                       # a step below this fraction of the fixed step is a rounding sliver
SLIVER = _values.SLIVER                  # [s] a step below this of a variable-step model is a rounding sliver


_NAN = {"Real": float("nan"), "Integer": 0, "Boolean": False, "String": ""}


def _bytes_to_json(obj):
    if isinstance(obj, (bytes, bytearray)):
        return {"__bytes__": base64.b64encode(bytes(obj)).decode("ascii")}
    raise TypeError(f"{type(obj).__name__} is not serializable")


def _json_to_bytes(d):
    return base64.b64decode(d["__bytes__"]) if set(d) == {"__bytes__"} else d


def _non_finite(obj, where="state"):
    """The path of the first float in a JSON-like state that is not finite (NaN, inf), or None:
    no field of a restored state may be (a state from a host's file, or changed by a host)."""
    if isinstance(obj, float):
        return None if math.isfinite(obj) else where
    if isinstance(obj, dict):
        items = obj.items()
    elif isinstance(obj, (list, tuple)):
        items = enumerate(obj)
    else:
        return None
    for key, value in items:
        bad = _non_finite(value, f"{where}[{key!r}]" if isinstance(key, int) else f"{where}.{key}")
        if bad:
            return bad
    return None


# ------------------------------------------------------------------ the base class
class FmuModel(_description.ModelDescription, _values.LoaderValues, Fmi2Slave):
    """A pythonfmu slave with the project's conventions.  A model sets the class attributes
    MODEL_NAME, VARIABLES (list of Var), EVENTS and READINGS (what its logEvents and
    logReadings hold),
    description, variable_step, and implements the hooks below; it never overrides an FMI
    entry point (they are wrapped by never_raises here)."""

    MODEL_NAME = None
    VARIABLES = []
    EVENTS = "Events of the model (status OK)"
    READINGS = LOG_CATEGORIES["logReadings"]
    STATE_VERSION = 1
    author = _description.LICENSING["author"]
    description = ""
    version = "0.1.0"
    variable_step = True          # canHandleVariableCommunicationStepSize
    default_experiment = dict(startTime="0", stopTime="10", stepSize="0.001")

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        for name in FMI_NAMES:
            if not getattr(getattr(cls, name), "never_raises", False):
                raise TypeError(f"{cls.__name__}.{name} overrides an FMI entry point of FmuModel; "
                                "implement the hook instead")
        cls.log_categories = {**LOG_CATEGORIES, "logEvents": cls.EVENTS, "logReadings": cls.READINGS}
        cls.VR = {v.name: i for i, v in enumerate(cls.VARIABLES)}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = self.MODEL_NAME
        variables = self.VARIABLES
        self.values = [v.start if v.causality in ("parameter", "input") else None for v in variables]
        self.initialized = False
        self.start_time = 0.0
        self.stop_time = None
        self.pending = []             # rejected inputs / invalid calls, reported by the next doStep
        self._types = [v.type for v in variables]
        self._in_index = [-1] * len(variables)       # index into input_store() of an input, else -1
        for vr, v in enumerate(variables):
            if v.causality == "input":
                self._in_index[vr] = self.input_index(v.name, vr)
        self._getters = None          # built on first use (the hooks may need the model's state)
        self._fast = None
        self._readers = {}            # tuple of value references: get_real's reader for them (or None)
        self._setters = {}            # tuple of value references: where set_real puts them (or None)
        # the vr list of the last call and its setter / reader (a list is never changed once
        # passed: pythonfmu makes one per call, the loader keeps its own)
        self._last_set = self._last_get = (None, None)

    # ------------------------------------------------------------- hooks of a model
    def input_store(self):
        """The list that holds the inputs (the per-step set path writes into it)."""
        return self.values

    def input_index(self, name, vr):
        """Index of input `name` in input_store()."""
        return vr

    def getter(self, vr, var):
        """A function of no argument giving the value of output (or calculated parameter) vr.

        `self` is a weak proxy of the instance here (as in fast_getters): the functions are
        kept by the instance, and a strong reference would make a cycle that keeps the
        instance (and what it holds, the plant's physics client) alive after
        fmi2FreeInstance until the garbage collector happens to run."""
        raise NotImplementedError

    def fast_getters(self):
        """Per value reference, after initialization: a function of no argument for a Real
        output that get_real may call directly (None: the checked path)."""
        return [None] * len(self.VARIABLES)

    def fast_reader(self, vrs):
        """After initialization, for a tuple vrs of Real outputs that all have fast_getters():
        a function of no argument returning the list get_real returns for them, computed in
        one go (e.g. several outputs of one computation), or None: one call of each getter.
        `self` is a weak proxy of the instance here (see getter)."""
        return None

    def begin_get(self):
        """Called at the start of every get call."""

    def initialize(self):
        """exitInitializationMode: raise ModelError (logged) to stay uninitialized."""

    def fixed_step(self):
        """The fixed communication step of the model [s], or None if it takes any step."""
        return None

    def step(self, t, h):
        """Advance from t to t + h; raise ModelError (logged, fmi2Error) if it cannot."""
        raise NotImplementedError

    def sliver_step(self, t, h):
        """A rounding sliver h (below SLIVER, or SLIVER_RTOL of fixed_step()): no step of the
        model; a model that keeps its own clock advances it here."""

    def model_state(self):
        """The model's own part of the FMU state (JSON-able; bytes allowed)."""
        return {}

    def restore_model_state(self, state):
        """Restore model_state()'s dict; may raise (the instance is then left unchanged only
        if nothing was assigned before the exception)."""

    # ------------------------------------------------------------- messages
    def error(self, msg):
        self.log(msg, Fmi2Status.error, "logStatusError")

    def event(self, msg, category="logEvents"):
        self.log(msg, Fmi2Status.ok, category)

    def parameters(self):
        """{name: value} of the parameters."""
        return {v.name: self.values[i] for i, v in enumerate(self.VARIABLES) if v.causality == "parameter"}

    def value(self, name):
        return self.values[self.VR[name]]

    # ------------------------------------------------------------- set
    def _bad_vr(self, vr, typ):
        return not 0 <= vr < len(self._types) or self._types[vr] != typ

    def _set(self, vrs, values, typ):
        art = "an" if typ[0] == "I" else "a"
        for vr, value in zip(vrs, values):
            if self._bad_vr(vr, typ):
                self.error(f"set{typ}: value reference {vr} is not {art} {typ} variable; ignored")
                self.pending.append(f"invalid value reference {vr}")
                continue
            var = self.VARIABLES[vr]
            name, causality = var.name, var.causality
            finite = typ != "Real" or math.isfinite(value)
            if causality == "parameter":
                if self.initialized:
                    self.error(f"set{typ}: {name} is a fixed parameter and cannot be set after "
                               "initialization; ignored")
                    self.pending.append(f"set {name} after initialization")
                elif not finite:
                    self.error(f"set{typ}: parameter {name} = {value!r} is not finite; ignored")
                    self.pending.append(f"non-finite parameter {name}")
                else:
                    self.values[vr] = {"Real": float, "Integer": int, "Boolean": bool}[typ](value)
            elif causality == "input":
                if not finite:
                    msg = f"input {name} = {value!r} is not finite; the previous value is kept"
                    self.error(f"set{typ}: {msg}")
                    self.pending.append(msg)
                else:
                    self.input_store()[self._in_index[vr]] = float(value) if typ == "Real" else value
            else:
                what = "an output" if causality == "output" else "a calculated parameter"
                self.error(f"set{typ}: {name} is {what} and cannot be set; ignored")
                self.pending.append(f"set {name}")

    def _setter(self, key):
        """Where set_real puts the values of the inputs `key` (a tuple of value references):
        a slice or a list of indices into input_store(), or None if one is not a Real input."""
        idx, n = self._in_index, len(self._in_index)
        where = [idx[vr] if 0 <= vr < n and self._types[vr] == "Real" else -1 for vr in key]
        if not where or min(where) < 0:
            return None
        if where == list(range(where[0], where[0] + len(where))):
            return slice(where[0], where[0] + len(where))
        return where

    @guarded_inline
    def set_real(self, vrs, values):
        try:
            if self.initialized:
                if vrs is self._last_set[0]:       # the loader's fast path passes its own list again
                    where = self._last_set[1]
                else:
                    try:
                        where = self._setters[tuple(vrs)]
                    except KeyError:
                        where = self._setters[tuple(vrs)] = self._setter(tuple(vrs))
                    self._last_set = (vrs, where)
                s = sum(values)
                if where is not None and s - s == 0.0 and len(values) == len(vrs):
                    # all finite inputs (the sum of finite values is finite, or overflows to
                    # the slow path below): the per-step case
                    u = self.input_store()
                    if type(where) is slice:
                        u[where] = values
                    else:
                        for i, v in zip(where, values):
                            u[i] = v
                    return
                idx, u, n = self._in_index, self.input_store(), len(self._in_index)
                for vr, v in zip(vrs, values):
                    i = idx[vr] if 0 <= vr < n else -1
                    if i >= 0 and v - v == 0.0:        # a finite input
                        u[i] = v
                    else:
                        self._set((vr,), (v,), "Real")
                return
            self._set(vrs, values, "Real")
        except Exception as e:  # noqa: BLE001  (see never_raises)
            return raised(self, "set_real", NONE, e, (vrs, values))

    @never_raises(NONE)
    def set_integer(self, vrs, values):
        self._set(vrs, values, "Integer")

    @never_raises(NONE)
    def set_boolean(self, vrs, values):
        self._set(vrs, values, "Boolean")

    @never_raises(NONE)
    def set_string(self, vrs, values):
        self._set(vrs, values, "String")

    # ------------------------------------------------------------- get
    def _get(self, vrs, typ):
        self.begin_get()
        if self._getters is None:
            me, getter = weakref.proxy(self), type(self).getter
            self._getters = [getter(me, vr, v) if v.causality in ("output", "calculatedParameter") else None
                             for vr, v in enumerate(self.VARIABLES)]
        out = []
        art = "an" if typ[0] == "I" else "a"
        for vr in vrs:
            if self._bad_vr(vr, typ):
                self.error(f"get{typ}: value reference {vr} is not {art} {typ} variable")
                out.append(_NAN[typ])
            elif self._getters[vr] is None:
                i = self._in_index[vr]
                out.append(self.values[vr] if i < 0 else self.input_store()[i])
            else:
                out.append(self._getters[vr]())
        return out

    def _reader(self, key):
        """get_real's function of no argument for the outputs `key` (a tuple of value
        references) after initialization, or None (parameters, inputs, bad references)."""
        fast = self._fast
        if fast is None:
            fast = self._fast = type(self).fast_getters(weakref.proxy(self))   # (see getter)
        n = len(fast)
        getters = [fast[vr] if 0 <= vr < n else None for vr in key]
        if None in getters:
            return None
        read = type(self).fast_reader(weakref.proxy(self), key)
        if read is not None:
            return read
        if len(getters) == 1:
            g = getters[0]
            return lambda: [g()]
        return lambda: [g() for g in getters]

    @guarded_inline
    def get_real(self, vrs):
        try:
            if self.initialized:
                if vrs is self._last_get[0]:       # (as in set_real)
                    read = self._last_get[1]
                else:
                    try:
                        read = self._readers[tuple(vrs)]
                    except KeyError:
                        read = self._readers[tuple(vrs)] = self._reader(tuple(vrs))
                    self._last_get = (vrs, read)
                if read is not None:
                    return read()
            return [float(x) for x in self._get(vrs, "Real")]
        except Exception as e:  # noqa: BLE001  (see never_raises)
            return raised(self, "get_real", NAN_LIST, e, (vrs,))

    @never_raises(lambda self, vrs: [0] * len(vrs))
    def get_integer(self, vrs):
        return [int(x) for x in self._get(vrs, "Integer")]

    @never_raises(lambda self, vrs: [False] * len(vrs))
    def get_boolean(self, vrs):
        return [bool(x) for x in self._get(vrs, "Boolean")]

    @never_raises(lambda self, vrs: [""] * len(vrs))
    def get_string(self, vrs):
        return [str(x) for x in self._get(vrs, "String")]

    # ------------------------------------------------------------- lifecycle
    @never_raises(NONE)
    def setup_experiment(self, start_time=0.0, stop_time=None, tolerance=None):
        self.start_time = float(start_time)
        self.stop_time = None if stop_time is None else float(stop_time)

    @never_raises(NONE)
    def enter_initialization_mode(self):
        pass

    @never_raises(NONE)
    def exit_initialization_mode(self):
        self.initialize()
        self.initialized = True
        self._fast = None
        self._readers = {}
        self._last_get = (None, None)

    @never_raises(NONE)
    def terminate(self):
        pass

    @guarded_inline
    def do_step(self, current_time, step_size):
        try:
            if self.pending:
                self.error(f"doStep at t = {current_time!r} s discarded: " + "; ".join(self.pending))
                self.pending = []
                return False
            if not self.initialized:
                self.error("doStep called before initialization (exitInitializationMode); discarded")
                return False
            h = self.fixed_step()
            if 0.0 < step_size < (SLIVER if h is None else SLIVER_RTOL * h):
                # an accumulated t += h grid's rounding sliver (1e-13 s at t = 1.9999999999999):
                # a no-op, status OK
                self.event(f"doStep at t = {current_time!r} s: a sliver step of {step_size!r} s (below "
                           + (f"{SLIVER:g} s" if h is None else f"{SLIVER_RTOL:g} of the fixed step {h!r} s")
                           + "): taken as a no-op")
                self.sliver_step(current_time, step_size)
                return True
            n = 1
            if h is not None:
                n = round(step_size / h) if math.isfinite(step_size) else 0
                # n fixed steps within STEP_RTOL, or within the rounding an accumulated t += h grid
                # can have gathered by t (t / h additions of at most eps t each)
                if n < 1 or abs(step_size - n * h) > (STEP_RTOL * step_size
                                                      + sys.float_info.epsilon * current_time * current_time / h):
                    self.log(f"doStep at t = {current_time!r} s: communicationStepSize = {step_size!r} s is not a "
                             f"whole multiple of the fixed step {h!r} s (the parameter comm_step); the step is "
                             "refused, the state is intact", Fmi2Status.discard)     # (category logStatusDiscard)
                    return False
            try:
                if n == 1:
                    self.step(current_time, step_size)
                else:       # n fixed steps, the inputs held
                    for k in range(n):
                        self.step(current_time + k * h, h)
            except ModelError as e:
                self.error(f"doStep at t = {current_time!r} s: {e}; discarded")
                return False
            return True
        except Exception as e:  # noqa: BLE001  (see never_raises)
            return raised(self, "do_step", FALSE, e, (current_time, step_size))

    # ------------------------------------------------------------- FMU state
    @never_raises(lambda self: {"model": None, "error": "getFMUstate failed"})
    def _get_fmu_state(self):
        return {"model": self.MODEL_NAME, "version": self.STATE_VERSION, "values": list(self.values),
                "initialized": self.initialized, "start_time": self.start_time, "stop_time": self.stop_time,
                "pending": list(self.pending), "model_state": self.model_state()}

    @never_raises(NONE)
    def _set_fmu_state(self, state):
        if (not isinstance(state, dict) or state.get("model") != self.MODEL_NAME
                or state.get("version") != self.STATE_VERSION):
            why = state.get("error") if isinstance(state, dict) else None
            raise ModelError(f"not an FMU state of {self.MODEL_NAME} (version {self.STATE_VERSION})"
                             + (f": {why}" if why else "") + "; the instance is unchanged")
        # a deep copy: the host may set one state many times
        state = json.loads(json.dumps(state, default=_bytes_to_json), object_hook=_json_to_bytes)
        bad = _non_finite(state)
        if bad:
            raise ModelError(f"the FMU state's {bad} is not finite; the instance is unchanged")
        if len(state["values"]) != len(self._types):
            raise ModelError(f"the state has {len(state['values'])} values, {self.MODEL_NAME} {len(self._types)}")
        values = [None if v is None else {"Real": float, "Integer": int, "Boolean": bool}[t](v)
                  for v, t in zip(state["values"], self._types)]
        self.restore_model_state(state["model_state"])
        self.values, self.initialized = values, bool(state["initialized"])
        self.start_time = float(state["start_time"])
        self.stop_time = None if state["stop_time"] is None else float(state["stop_time"])
        self.pending = list(state["pending"])
        self._fast = None
        self._readers = {}
        self._last_get = (None, None)

    # pythonfmu calls these two on the class: classmethods, whose failure is not logged (no
    # instance) but shows at the following fmi2SetFMUstate, which refuses the result.
    @classmethod
    @never_raises(lambda cls, state: b"{}")
    def _fmu_state_to_bytes(cls, state):
        return json.dumps(state, sort_keys=True, default=_bytes_to_json).encode("utf-8")

    @classmethod
    @never_raises(lambda cls, data: {"model": None, "error": "not a serialized state"})
    def _fmu_state_from_bytes(cls, data):
        try:
            s = json.loads(bytes(data).decode("utf-8"), object_hook=_json_to_bytes)
            if not isinstance(s, dict) or s.get("model") != cls.MODEL_NAME:
                raise ValueError
        except Exception:  # noqa: BLE001  (a foreign state is refused by setFMUstate, not here)
            return {"model": None, "error": f"the bytes are not a serialized FMU state of {cls.MODEL_NAME}"}
        return s
