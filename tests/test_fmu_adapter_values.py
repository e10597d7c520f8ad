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
        version, self.n_in, self.n_out, self.n_aux = layout[:4]
        assert version == 1
        self.inputs = [tuple(layout[4 + 2 * k:6 + 2 * k]) for k in range(self.n_in)]
        at = 4 + 2 * self.n_in
        self.outputs = [tuple(layout[at + 10 * k:at + 10 * (k + 1)]) for k in range(self.n_out)]
        assert len(layout) == at + 10 * self.n_out
        self.header = 5
        self.mem = memoryview(bytearray(8 * (self.header + self.n_in + self.n_out + self.n_aux)))
        model._lc_attach(self.mem)
        self.mask = 0

    def values(self):
        return struct.unpack_from(f"{len(self.mem) // 8}d", self.mem, 0)

    def set(self, vr, value):
        k = [v for v, _ in self.inputs].index(vr)
        struct.pack_into("d", self.mem, 8 * (self.header + k), value)
        self.mask |= 1 << k

    def call(self, method, t=0.0, h=0.0):
        struct.pack_into("4d", self.mem, 0, self.values()[0], t, h, float(self.mask))
        self.mask = 0
        return getattr(self.m, method)()

    def read(self, vr):
        v = self.values()
        ins = [x for x, _ in self.inputs]
        if vr in ins:
            return v[self.header + ins.index(vr)]
        k = [o[0] for o in self.outputs].index(vr)
        return v[self.header + self.n_in + k]


def test_the_layout_names_every_input_and_output_and_the_pd_law(fmu):
    s = Slave(fmu, inputs=START)
    a = Array(s.m)
    vr = s.vr
    assert [v for v, _ in a.inputs] == [vr[n] for n in INPUT_NAMES] and {t for _, t in a.inputs} == {0}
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
        assert a.call("_lc_step", k * 1e-3, 1e-3) is ref.step() is True
        values = a.values()
        assert values[0] == 1.0 and values[3] == 0.0
        assert [a.read(s.vr[n]) for n in names] == ref.get(*names) == s.get(*names)
        assert [a.read(s.vr[n]) for n in REAL_OUTPUTS] == ref.get(*REAL_OUTPUTS)
        assert a.read(s.vr["stance"]) == float(ref.stance())
        assert values[-6:] == (*s.m.core.Kp, *s.m.core.Kd)
    assert not s.errors() and s.m._lc_plans     # (the hand-over plans were built per mask)
