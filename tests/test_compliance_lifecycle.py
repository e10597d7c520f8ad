"""Lifecycle, FMU state and determinism of every FMU of the project (compliance_fmus.FMUS).

- 500 instantiate/free cycles of LegController.fmu in one process (its loader pools the
  instances; the plant's are really freed, each with its physics client), in the C host
  (Python loaded by the FMU) and in fmpy (the host's Python): the resident set size grows by
  a bounded amount;
- fmi2Reset returns to the initial state; an FMU state taken from one instance and set into
  another reproduces its future exactly; a serialized state survives a new process (and a
  different importer);
- the same inputs give bit-identical outputs in two separate processes.
"""

import re
import subprocess
import sys

import compliance_fmus as cs
import pytest

CYCLES, WARMUP = 500, 50
MAX_GROWTH_KB = 4096  # after the warm-up; measured: a few hundred kB (see docs/fmu-in-other-tools.md)


@pytest.fixture(scope="module", params=cs.IDENTS)
def m(request):
    return cs.model(request.param)


@pytest.fixture(scope="module")
def lc():
    return cs.model(cs.MODEL_IDENTIFIER)


def cycles_line(m):
    sets = {"f_n": 5.0, "theta[1]": 0.6, "Kp[1]": 7.0}
    return f"cycles {CYCLES} {WARMUP} {m.guid} " + " ".join(f"{m.vr[n]} {v!r}" for n, v in sets.items())


def parse_cycles(run):
    line = next(ln for ln in run.lines if ln[0] == "cycles")
    text = " ".join(line)
    worst = re.search(r"worst (\w+)", text).group(1)
    warm = int(re.search(r"rss_kb_after_warmup (\d+)", text).group(1))
    end = int(re.search(r"rss_kb_end (\d+)", text).group(1))
    return worst, warm, end


@pytest.mark.parametrize("host", ["c", "fmpy"])
def test_500_instantiate_free_cycles_bounded_memory(lc, host):
    m = lc
    lines = ["load LegController", cycles_line(m)]
    run = (cs.run_c_host(lines, timeout=300) if host == "c" else cs.run_fmpy(lines, timeout=300)).check()
    worst, warm, end = parse_cycles(run)
    growth = end - warm
    print(f"{host}: {CYCLES} instantiate/free cycles: RSS {warm} kB after {WARMUP}, {end} kB at the end "
          f"(+{growth} kB, {growth / (CYCLES - WARMUP):.2f} kB per cycle)")
    assert worst in ("OK", "Warning"), run.stderr
    assert growth < MAX_GROWTH_KB, f"RSS grew by {growth} kB over {CYCLES - WARMUP} cycles"


def run_lines(m, slot, k_from, k_to):
    return cs.step_lines(m, slot, k_from, k_to)


def test_reset_returns_to_the_initial_state(m):
    n = 150

    def once(slot):
        return [*cs.init_lines(m, slot, params=m.case.parameters), *run_lines(m, slot, 0, n)]

    script = [*cs.header(m), *once(0), "reset 0", *once(0), "free 0",
              f"instantiate 1 fresh {m.guid} 0", *once(1)]
    run = cs.run_c_host(script).check()
    assert set(run.statuses()) <= {"ok", "OK"}, run.stdout
    v = run.values()
    k = len(v) // 3
    first, second, fresh = v[:k], v[k:2 * k], v[2 * k:]
    assert first == second, "after fmi2Reset the same run gives other outputs"
    assert first == fresh, "a reset instance differs from a fresh one"
    # parameters are back to their start values after the reset
    name = next(n for n in m.case.parameters if m.vars[n].type == "Real")
    after = cs.run_c_host([*cs.header(m), *cs.init_lines(m, params={name: 2 * m.case.parameters[name]}),
                           "reset 0", "setup 0 0", "enter 0", f"get_real 0 {m.vr[name]}"]).check()
    assert after.values()[-1] == [m.start(name)]


def test_state_from_one_instance_reproduces_its_future_in_another(m):
    n1, n2 = 120, 260
    script = [*cs.header(m), *cs.init_lines(m, params=m.case.parameters), *run_lines(m, 0, 0, n1),
              "get_state 0 0", "# continue instance 0",
              *run_lines(m, 0, n1, n2),
              f"instantiate 1 other {m.guid} 0", "set_state 1 0", *run_lines(m, 1, n1, n2),
              "set_state 0 0", *run_lines(m, 0, n1, n2),            # rewind instance 0 itself
              "last_successful_time 1", "free_state 0 0", "free 0", "free 1"]
    run = cs.run_c_host(script).check()
    assert set(run.statuses()) <= {"ok", "OK"}, run.stdout + run.stderr
    v = run.values()
    tail = len(cs.get_lines(m, 0)) * (n2 - n1)
    continued, other, rewound = v[-3 * tail:-2 * tail], v[-2 * tail:-tail], v[-tail:]
    assert other == continued, "the state set into another instance does not reproduce the future"
    assert rewound == continued
    lst = next(ln for ln in run.lines if ln[0] == "last_successful_time")
    assert float(lst[2]) == pytest.approx(n2 * m.case.step, abs=1e-12)


@pytest.mark.parametrize("second_host", ["c", "fmpy"])
def test_serialized_state_survives_a_new_process(m, tmp_path, second_host):
    n1, n2 = 150, 300
    blob = tmp_path / "state.bin"
    first = cs.run_c_host([*cs.header(m), *cs.init_lines(m, params=m.case.parameters),
                           *run_lines(m, 0, 0, n1), "get_state 0 0", f"serialize 0 0 {blob}",
                           "free_state 0 0", "free 0"]).check()
    assert first.statuses("serialize") == ["OK"] and blob.stat().st_size > 24
    resume = [*cs.header(m, name="resumed"), f"deserialize 0 0 {blob}", "set_state 0 0", "free_state 0 0",
              *run_lines(m, 0, n1, n2), "free 0"]
    second = (cs.run_c_host(resume) if second_host == "c" else cs.run_fmpy(resume)).check()
    assert set(second.statuses()) <= {"ok", "OK"}, second.stdout + second.stderr
    whole = cs.run_c_host(cs.nominal_script(m, n=n2)).check()
    expected = whole.values()[-len(cs.get_lines(m, 0)) * (n2 - n1):]
    assert second.values() == expected, "the deserialized state does not continue the run"


def test_free_instance_releases_the_model_at_once(m):
    """fmi2FreeInstance drops the Python model object that ran by reference counting, without
    waiting for the garbage collector (disabled here): a reference cycle in an adapter (the
    base's cached getters closing over the instance did) would keep it, and what it holds (the
    plant's PyBullet client), alive after the host freed it."""
    lines = "\n".join([*cs.init_lines(m, params=m.case.parameters), *cs.step_lines(m, 0, 0, 5)])
    code = f"""
import gc, sys
gc.disable()
sys.path.insert(0, {str(cs.ROOT / 'tests')!r})
import compliance_fmus as cs
from fmpy.fmi2 import FMU2Slave
m = cs.Model({str(m.dir)!r})
def alive():
    return [o for o in gc.get_objects() if type(o).__name__ == m.ident and hasattr(o, "to_xml")]
f = FMU2Slave(guid=m.guid, unzipDirectory=str(m.dir), modelIdentifier=m.ident, instanceName="x")
f.instantiate()
for line in {lines!r}.splitlines():
    a = line.split()
    if a[0] == "setup": f.setupExperiment(startTime=0.0)
    elif a[0] == "enter": f.enterInitializationMode()
    elif a[0] == "exit": f.exitInitializationMode()
    elif a[0] == "step": f.doStep(float(a[2]), float(a[3]))
    elif a[0] == "set_real": f.setReal([int(x) for x in a[2::2]], [float(x) for x in a[3::2]])
    elif a[0] == "set_bool": f.setBoolean([int(x) for x in a[2::2]], [bool(int(x)) for x in a[3::2]])
    elif a[0] == "get_real": f.getReal([int(x) for x in a[2:]])
    elif a[0] == "get_bool": f.getBoolean([int(x) for x in a[2:]])
import weakref
(model,) = alive()
ref = weakref.ref(model)
del model
f.terminate()
f.freeInstance()
print("released", ref() is None, "left", len(alive()))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    # the model that ran is gone; a pooled FMU keeps one fresh (reset) object, another none
    assert proc.stdout.split()[-4:] == ["released", "True", "left", "1" if m.case.pooled else "0"], \
        proc.stdout + proc.stderr[-2000:]


def test_corrupt_serialized_state_is_refused(m, tmp_path):
    blob = tmp_path / "junk.bin"
    blob.write_bytes(cs.with_checksum(b"LCFMUS01" + b"\x02\x00\x00\x00" + b"\x04\x00\x00\x00" + b"\x00" * 16
                                      + b"{not json"))
    junk2 = tmp_path / "short.bin"
    junk2.write_bytes(b"xx")
    run = cs.run_c_host([*cs.header(m), f"deserialize 0 0 {blob}", "reset 0", f"deserialize 0 1 {junk2}",
                         "free 0"]).check()
    assert run.statuses("deserialize") == ["Error", "Error"]
    assert "the payload is not a JSON object" in run.stderr and "not a serialized FMU state" in run.stderr


@pytest.mark.parametrize("host", ["c", "fmpy"])
def test_same_inputs_bit_identical_in_two_processes(m, host):
    lines = cs.nominal_script(m)
    runner = cs.run_c_host if host == "c" else cs.run_fmpy
    a, b = runner(lines).check(), runner(lines).check()
    assert a.stdout == b.stdout
    assert len(a.values()) == len(cs.get_lines(m, 0)) * (cs.N_STEPS + 1)
