"""The values the loader keeps in C (fmu_src/loader/lc_values.h), a part of the adapters'
shared base fmu_base.py (bundled beside it: fmu_base.py, "Private names").

Per communication step a host sets the inputs, reads the outputs and steps.  Each of those
FMI calls used to enter Python.  With this part the loader holds the instance's inputs and
outputs in one array of doubles, which the Python instance sees as a memoryview:
fmi2SetReal/SetBoolean of inputs write into the array, fmi2GetReal/GetBoolean of inputs and
outputs read from it, and fmi2DoStep makes the one call into Python, `_lc_step`: the inputs
set since the last call are handed to the model (the values, their order and their types
as the model's own set path stores them), do_step runs, and the inputs, outputs and
coefficients are written back.  An output that depends directly on an input set since then
(direct feedthrough) is either evaluated in C from the coefficients (`formulas`: the leg
controller's PD law) or read from Python (`_lc_sync`).  Everything else (parameters,
non-finite values, value references the array does not hold, any other FMI call) goes to
the model's own entry points as before, after the inputs set in C were handed over.

The array: HEADER doubles (armed: the values are the model's, after initialization; t and
h of the step; the mask of the inputs set in C; skip_h: a step of at least this size needs
no call, see STEP_CHANGES_OUTPUTS), then the inputs (all of the model's, in
value-reference order), then the kept outputs, then the coefficients.  A model keeps
outputs by implementing `value_outputs`; by default none is kept and every call goes to
Python as before.
"""

import struct
import weakref

HEADER = 5                  # armed, t, h, mask of the inputs set in C since the last hand-over, skip_h
LAYOUT_VERSION = 1
MAX_INPUTS = 52             # the mask is carried in a double
SLIVER = 1e-9               # fmu_base.SLIVER: do_step takes a smaller step of a variable-step model as a sliver
REAL, BOOLEAN = 0, 1
NO_FORMULA, PD = 0, 1       # PD: out = aux[a] (out[b] - in[c]) + aux[d] (out[e] - in[f]) (eq. 4.12)
_HEAD = struct.Struct("4d")
INF = float("inf")
_ARMED = struct.Struct("d")


class LoaderValues:
    """The loader's side of the values (see the module docstring); a mixin of FmuModel."""

    # False: the model is stateless, a step does nothing but check its size (its outputs are
    # a function of the inputs and parameters).  Then a step that do_step would take as one
    # step of the model, with nothing pending, needs no call into Python at all (skip_h).
    STEP_CHANGES_OUTPUTS = True

    def value_outputs(self):
        """The outputs the loader keeps in C, or None (the default: none, every get goes to
        Python).  A tuple (vrs, n_aux, read, formulas, step_read, step_first):
        - vrs: value references of Real or Boolean outputs;
        - read(): after initialization, the values get_real / get_boolean give for vrs, in
          order, then n_aux coefficients;
        - formulas: {output vr: (PD, aux index, output vr, input vr, aux index, output vr,
          input vr)}: outputs the loader evaluates in C from the other values (always: the
          formula must give what get_real gives);
        - step_read(): the values of vrs[step_first:] only, what a step changes (the
          coefficients, the formulas' outputs and the inputs it leaves as they are), or None:
          read() after every step.
        `self` is a weak proxy of the instance in read (see FmuModel.getter)."""
        return None

    # ------------------------------------------------------------- called by the loader
    def _lc_layout(self):
        """The array's layout as a flat list of ints, or [] (nothing kept): version, the counts
        of inputs, outputs and coefficients, step_first (-1: no step_read); per input its vr,
        type and index in input_store(); per output its vr, type, mask of the inputs it
        depends on, formula kind and the formula's six slots."""
        self._lc_mem = None
        plan = type(self).value_outputs(weakref.proxy(self))
        inputs = [vr for vr, v in enumerate(self.VARIABLES) if v.causality == "input"]
        if plan is None or len(inputs) > MAX_INPUTS or any(self._types[vr] not in ("Real", "Boolean")
                                                             for vr in inputs):
            return []
        out_vrs, n_aux, read, formulas, step_read, step_first = plan
        slot_in = {vr: k for k, vr in enumerate(inputs)}
        slot_out = {vr: k for k, vr in enumerate(out_vrs)}
        index = self._in_index
        self._lc_inputs = [(index[vr], self._types[vr] == "Boolean") for vr in inputs]
        where = [i for i, _ in self._lc_inputs]
        contiguous = where == list(range(where[0], where[0] + len(where))) if where else True
        self._lc_in_slice = slice(where[0], where[0] + len(where)) if where and contiguous else None
        self._lc_read = read
        self._lc_step_read = step_read
        self._lc_store = None
        self._lc_plans = {}
        self._lc_pack = struct.Struct(f"{HEADER + len(inputs) + len(out_vrs) + n_aux}d")
        self._lc_unpack_in = struct.Struct(f"{len(inputs)}d")
        names = {v.name: vr for vr, v in enumerate(self.VARIABLES)}
        layout = [LAYOUT_VERSION, len(inputs), len(out_vrs), n_aux, -1 if step_read is None else step_first]
        for vr in inputs:
            layout += [vr, BOOLEAN if self._types[vr] == "Boolean" else REAL, index[vr]]
        for vr in out_vrs:
            mask = 0
            for name in self.output_dependencies(self.VARIABLES[vr].name):
                if names[name] in slot_in:
                    mask |= 1 << slot_in[names[name]]
            f = formulas.get(vr)
            args = ([f[1], slot_out[f[2]], slot_in[f[3]], f[4], slot_out[f[5]], slot_in[f[6]]]
                    if f else [0] * 6)
            layout += [vr, BOOLEAN if self._types[vr] == "Boolean" else REAL, mask, f[0] if f else NO_FORMULA,
                       *args]
        return layout

    def _lc_attach(self, mem):
        """The loader's array (a writable memoryview of bytes), laid out as _lc_layout said."""
        self._lc_mem = mem

    def _lc_push(self, mask):
        """Hand the inputs of `mask` (set in C) to the model, as its set path stores them."""
        plan = self._lc_plans.get(mask)
        if plan is None:
            plan = self._lc_plans[mask] = self._lc_plan(mask)
        values = self._lc_unpack_in.unpack_from(self._lc_mem, 8 * HEADER)
        store = self.input_store()
        for where, k, boolean in plan:
            if boolean:
                store[where] = values[k] != 0.0
            else:
                store[where] = values[k]

    def _lc_plan(self, mask):
        """(store index or slice, values index or slice, Boolean) per run of `mask`'s inputs:
        a run of Real inputs contiguous in the store is one slice assignment."""
        plan = []
        for k, (i, boolean) in enumerate(self._lc_inputs):
            if not mask >> k & 1:
                continue
            if plan and not boolean and not plan[-1][2] and type(plan[-1][0]) is slice \
                    and plan[-1][0].stop == i and plan[-1][1].stop == k:
                plan[-1] = (slice(plan[-1][0].start, i + 1), slice(plan[-1][1].start, k + 1), False)
            elif boolean:
                plan.append((i, k, True))
            else:
                plan.append((slice(i, i + 1), slice(k, k + 1), False))
        return plan

    def _lc_pull(self):
        """Write the model's inputs, kept outputs and coefficients into the array (armed), or
        only armed = 0 before initialization or if the outputs cannot be read (every get then
        goes to the model's own entry points, which report what is wrong)."""
        mem = self._lc_mem
        self._lc_store = None
        if not self.initialized:
            _ARMED.pack_into(mem, 0, 0.0)
            return
        try:
            store = self.input_store()
            self._lc_store = store if type(store) is list else None
            if self._lc_in_slice is not None:
                ins = store[self._lc_in_slice]
            else:
                ins = [store[i] for i, _ in self._lc_inputs]
            skip = INF if self.STEP_CHANGES_OUTPUTS or self.pending or self.fixed_step() is not None else SLIVER
            self._lc_pack.pack_into(mem, 0, 1.0, 0.0, 0.0, 0.0, skip, *ins, *self._lc_read())
        except Exception:  # noqa: BLE001  (the model's own get reports it)
            _ARMED.pack_into(mem, 0, 0.0)

    def _lc_step(self):
        """fmi2DoStep: the inputs set in C, do_step(t, h), the values back; do_step's result."""
        _, t, h, mask = _HEAD.unpack_from(self._lc_mem, 0)
        if mask:
            self._lc_push(int(mask))
        ok = self.do_step(t, h)
        self._lc_pull()
        return ok

    def _lc_step_fast(self, t, h):
        """fmi2DoStep when the array held the model's values and the loader wrote the inputs
        set in C into _lc_store (the list input_store() gave at the last pull) itself:
        do_step(t, h), then step_read()'s values (the loader writes them into the array), or
        do_step's result after a full pull (a step refused or failed, another input store)."""
        ok = self.do_step(t, h)
        if ok is True and self.input_store() is self._lc_store:
            try:
                return self._lc_step_read()
            except Exception:  # noqa: BLE001  (the model's own get reports it)
                pass
        self._lc_pull()
        return ok

    def _lc_sync(self):
        """The inputs set in C to the model, the values back (before another call into Python,
        or to read an output that depends on them)."""
        mask = int(_HEAD.unpack_from(self._lc_mem, 0)[3])
        if mask:
            self._lc_push(mask)
        self._lc_pull()
