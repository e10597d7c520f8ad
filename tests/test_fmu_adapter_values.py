"""The Python side of the values the loader keeps in C (fmu_src/loader_values.py), run
in-process on the LegController adapter: the layout it gives the loader, and the array it
writes at each step, against an instance driven through set_real/get_real/do_step."""

import math
import struct

from fmu_adapter_support import START, Slave

from lc_core.interface import INPUT_NAMES, REAL_OUTPUTS, TAU_NAMES


class Array:
    """The loader's side (lc_values.h) in Python: the layout parsed, the array, the mask."""

    def __init__(self, model):
        self.m = model
        layout = model._lc_layout()
        version, self.n_in, self.n_out, self.n_aux, self.step_first = layout[:5]
        assert version == 1
        self.inputs = [tuple(layout[5 + 3 * k:8 + 3 * k]) for k in range(self.n_in)]
        at = 5 + 3 * self.n_in
        self.outputs = [tuple(layout[at + 10 * k:at + 10 * (k + 1)]) for k in range(self.n_out)]
        assert len(layout) == at + 10 * self.n_out
        self.header = 5
        self.mem = memoryview(bytearray(8 * (self.header + self.n_in + self.n_out + self.n_aux)))
        model._lc_attach(self.mem)
        self.mask = 0

    def step_fast(self, t, h):
        """lc_values.h's values_step_fast: the inputs set written into the model's input list,
        _lc_step_fast, its values into the array; do_step's result."""
        values = self.values()
        for k, (_, typ, where) in enumerate(self.inputs):
            if self.mask >> k & 1:
                x = values[self.header + k]
                self.m._lc_store[where] = x != 0.0 if typ else x
        self.mask = 0
        r = self.m._lc_step_fast(t, h)
        if type(r) is tuple:
            struct.pack_into(f"{len(r)}d", self.mem, 8 * (self.header + self.n_in + self.step_first), *r)
            return True
        return r

    def values(self):
        return struct.unpack_from(f"{len(self.mem) // 8}d", self.mem, 0)

    def set(self, vr, value):
        k = [v for v, *_ in self.inputs].index(vr)
        struct.pack_into("d", self.mem, 8 * (self.header + k), value)
        self.mask |= 1 << k

    def call(self, method, t=0.0, h=0.0):
        struct.pack_into("4d", self.mem, 0, self.values()[0], t, h, float(self.mask))
        self.mask = 0
        return getattr(self.m, method)()

    def formula(self, vr):
        """An output's PD formula (kind 1) on the array, as lc_values.h's values_pd."""
        o = self.outputs[[o[0] for o in self.outputs].index(vr)]
        assert o[3] == 1
        v = self.values()
        ins, out = v[self.header:self.header + self.n_in], v[self.header + self.n_in:]
        aux = out[self.n_out:]
        a, b, c, d, e, f = o[4:]
        return aux[a] * (out[b] - ins[c]) + aux[d] * (out[e] - ins[f])

    def read(self, vr):
        v = self.values()
        ins = [x for x, *_ in self.inputs]
        if vr in ins:
            return v[self.header + ins.index(vr)]
        k = [o[0] for o in self.outputs].index(vr)
        return v[self.header + self.n_in + k]


def test_the_layout_names_every_input_and_output_and_the_pd_law(fmu):
    s = Slave(fmu, inputs=START)
    a = Array(s.m)
    vr = s.vr
    assert a.inputs == [(vr[n], 0, k) for k, n in enumerate(INPUT_NAMES)] and a.step_first == 3
    assert [o[0] for o in a.outputs] == [vr[n] for n, *_ in fmu.OUTPUTS] and a.n_aux == 6
    slot = {n: k for k, n in enumerate(INPUT_NAMES)}
    out_slot = {n: k for k, (n, *_) in enumerate(fmu.OUTPUTS)}
    for o in a.outputs:
        name = fmu.VARIABLES[o[0]].name
        assert o[1] == (1 if name == "stance" else 0)
        if name in TAU_NAMES:
            j = name[4]
            assert o[2] == (1 << slot[f"theta[{j}]"]) | (1 << slot[f"dtheta[{j}]"])
            assert list(o[3:]) == [1, int(j) - 1, out_slot[f"theta_ref[{j}]"], slot[f"theta[{j}]"],
                                   2 + int(j), out_slot[f"dtheta_ref[{j}]"], slot[f"dtheta[{j}]"]]
        else:
            assert o[2:] == (0,) * 8, name


def test_before_initialization_the_array_is_not_armed(fmu):
    s = Slave(fmu, init=False)
    a = Array(s.m)
    a.call("_lc_sync")
    assert a.values()[0] == 0.0


def test_the_array_follows_an_instance_driven_through_its_entry_points(fmu):
    """600 steps with the inputs set in the array (some, or all, per step): the inputs handed
    over as set_real stores them, and after each step the array holds what get_real and
    get_boolean give, the PD law's coefficients, and armed = 1."""
    s, ref = Slave(fmu, inputs=START), Slave(fmu, inputs=START)
    a = Array(s.m)
    a.call("_lc_sync")
    assert a.values()[0] == 1.0
    names = list(INPUT_NAMES)
    for k in range(600):
        new = {"f_n": 25.0 if k % 250 > 100 else 0.0, "theta[1]": START["theta[1]"] + 0.1 * math.sin(k / 9),
               "dtheta[3]": math.cos(k / 4)}
        if k % 3 == 0:
            new["omega_mod"] = 0.01 * k
        for n, v in new.items():
            a.set(s.vr[n], v)
        ref.set(**new)
        # the loader's two step paths: its own hand-over (values_step_fast) and the model's
        ok = a.step_fast(k * 1e-3, 1e-3) if k % 2 else a.call("_lc_step", k * 1e-3, 1e-3)
        assert ok is ref.step() is True
        values = a.values()
        assert values[0] == 1.0
        assert [a.read(s.vr[n]) for n in names] == ref.get(*names) == s.get(*names)
        # the torques by their formula, on the array's values (the loader's values_pd)
        assert [a.formula(s.vr[n]) for n in TAU_NAMES] == ref.get(*TAU_NAMES)
        rest = [n for n in REAL_OUTPUTS if n not in TAU_NAMES]
        assert [a.read(s.vr[n]) for n in rest] == ref.get(*rest)
        assert a.read(s.vr["stance"]) == float(ref.stance())
        assert values[-6:] == (*s.m.core.Kp, *s.m.core.Kd)
    assert not s.errors() and s.m._lc_plans     # (the hand-over plans were built per mask)
