"""Bad input to LegController.fmu: every case gets an FMI error status and a logged message,
never a crash or a hang.  Each case runs in its own process (so that a crash would show as a
crash, with a timeout against hangs), through the C host (the FMU loads Python itself) and
through fmpy (the host's Python).  The statuses are the ones documented in
docs/fmu-in-other-tools.md ("Status of bad input"); fmi2Error puts the instance in the FMI error
state, from which fmi2Reset (checked at the end of each case) recovers.
"""

import math
import re

import compliance_fmus as cs
import pytest

TIMEOUT = 60


def init(m, slot=0, **params):
    return cs.init_lines(m, slot, params=params)


def ok_after_reset(m):
    """After the error: fmi2Reset and a normal short run work again."""
    return ["reset 0", *init(m), *cs.step_lines(m, 0, 0, 3)]


def case_nonfinite_inputs(m):
    out = []
    for name, bad in (("f_n", "nan"), ("theta[1]", "inf"), ("dtheta[3]", "-inf"), ("omega_mod", "nan")):
        out.append(([*init(m), *cs.step_lines(m, 0, 0, 2), f"set_real 0 {m.vr[name]} {bad}",
                     f"get_real 0 {m.vr[name]}", "step 0 0.002 0.001", *ok_after_reset(m)],
                    {"set_real": ["OK", "OK", "Error", "OK", "OK", "OK"],
                     "step": ["OK", "OK", "Error", "OK", "OK", "OK"]},
                    rf"setReal: input {re.escape(name)} = .*(nan|inf).* is not finite"))
    return out


def case_nonfinite_input_before_initialization(m):
    return [([f"set_real 0 {m.vr['f_n']} nan", "setup 0 0", *ok_after_reset(m)],
             {"set_real": ["Error", "OK", "OK", "OK"], "setup": ["Error", "OK"]},
             r"input f_n = nan is not finite")]


def case_step_size(m):
    out = []
    for h in ("0", "-0.001", "nan", "inf"):
        out.append(([*init(m), *cs.step_lines(m, 0, 0, 1), f"step 0 0.001 {h}", *ok_after_reset(m)],
                    {"step": ["OK", "Error", "OK", "OK", "OK"]},
                    r"fmi2DoStep at t = 0.001 s: communicationStepSize = .* must be finite and > 0"))
    out.append(([*init(m), "step 0 nan 0.001", *ok_after_reset(m)], {"step": ["Error", "OK", "OK", "OK"]},
                r"currentCommunicationPoint = nan s is not finite"))
    return out


def case_invalid_parameters(m):
    out = []
    for name, value in (("beta", 2.0), ("T_sw", -0.25), ("H", 1.0), ("kappa", 0.0)):
        out.append(([*init(m, **{name: value}), "step 0 0 0.001", *ok_after_reset(m)],
                    {"exit": ["Error", "OK"], "step": ["Error", "OK", "OK", "OK"]},
                    rf"exitInitializationMode: parameter {name} = {value!r}"))
    out.append((["setup 0 0", "enter 0", f"set_real 0 {m.vr['T_sw']} nan", *ok_after_reset(m)],
                {"set_real": ["Error", "OK", "OK", "OK"]}, r"parameter T_sw = nan is not finite"))
    # initial outputs asked for in Initialization Mode with an invalid parameter
    out.append((["setup 0 0", "enter 0", f"set_real 0 {m.vr['beta']} 2.0", f"get_real 0 {m.vr['phi']}",
                 *ok_after_reset(m)], {"get_real": ["Error", "OK", "OK", "OK", "OK"]},
                r"initial outputs cannot be computed: parameter beta = 2\.0"))
    return out


def case_out_of_order(m):
    return [
        # doStep before initialization
        (["step 0 0 0.001", *ok_after_reset(m)], {"step": ["Error", "OK", "OK", "OK"]},
         r"fmi2DoStep: illegal call sequence: called in state instantiated"),
        (["setup 0 0", "enter 0", "step 0 0 0.001", *ok_after_reset(m)], {"step": ["Error", "OK", "OK", "OK"]},
         r"fmi2DoStep: illegal call sequence: called in state initializationMode"),
        # setReal of a fixed parameter after initialization
        ([*init(m), f"set_real 0 {m.vr['beta']} 0.7", f"get_real 0 {m.vr['beta']}", "step 0 0 0.001",
          *ok_after_reset(m)],
         {"set_real": ["OK", "Error", "OK", "OK", "OK"], "step": ["Error", "OK", "OK", "OK"]},
         r"beta is a fixed parameter and cannot be set after initialization"),
        ([*init(m), f"set_bool 0 {m.vr['stance_start']} 0", *ok_after_reset(m)],
         {"set_bool": ["Error"]}, r"stance_start is a fixed parameter"),
        # the rest of the state machine
        (["exit 0", *ok_after_reset(m)], {"exit": ["Error", "OK"]},
         r"fmi2ExitInitializationMode: illegal call sequence"),
        (["setup 0 0", "enter 0", "enter 0", *ok_after_reset(m)], {"enter": ["OK", "Error", "OK"]},
         r"fmi2EnterInitializationMode: illegal call sequence: called in state initializationMode"),
        ([f"get_real 0 {m.vr['tau[1]']}", *ok_after_reset(m)], {"get_real": ["Error", "OK", "OK", "OK", "OK"]},
         r"fmi2GetReal: illegal call sequence: called in state instantiated"),
        ([*init(m), "terminate 0", "step 0 0 0.001", *ok_after_reset(m)], {"step": ["Error", "OK", "OK", "OK"]},
         r"fmi2DoStep: illegal call sequence: called in state terminated"),
        # an error state is sticky until fmi2Reset (or fmi2SetFMUstate)
        ([*init(m), "step 0 0 0", "step 0 0 0.001", f"get_real 0 {m.vr['phi']}", *ok_after_reset(m)],
         {"step": ["Error", "Error", "OK", "OK", "OK"], "get_real": ["OK", "OK", "OK", "OK", "OK", "OK"]},
         r"fmi2DoStep: not allowed in the error state \(entered after: fmi2DoStep at t = 0 s"),
    ]


def case_bad_references(m):
    return [
        ([*init(m), "set_real 0 999 1.0", *ok_after_reset(m)], {"set_real": ["OK", "Error"]},
         r"value reference 999 is not a Real variable"),
        ([*init(m), "get_real 0 999", *ok_after_reset(m)], {"get_real": ["OK", "Error"]},
         r"value reference 999 is not a Real variable"),
        ([*init(m), f"set_real 0 {m.vr['tau[1]']} 1.0", *ok_after_reset(m)], {"set_real": ["OK", "Error"]},
         r"tau\[1\] is an output and cannot be set"),
        ([*init(m), "set_int 0 0 1", *ok_after_reset(m)], {"set_int": ["Error"]},
         r"value reference 0 is not an Integer variable"),
    ]


CASES = {
    "nonfinite-input": case_nonfinite_inputs,
    "nonfinite-before-init": case_nonfinite_input_before_initialization,
    "step-size": case_step_size,
    "invalid-parameter": case_invalid_parameters,
    "out-of-order": case_out_of_order,
    "bad-reference": case_bad_references,
}


@pytest.mark.parametrize("host", ["c", "fmpy"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_gets_an_error_status_and_a_message(case, host):
    m = cs.model()
    for body, expected, message in CASES[case](m):
        lines = [*cs.header(m), *body, "free 0"]
        runner = cs.run_c_host if host == "c" else cs.run_fmpy
        run = runner(lines, timeout=TIMEOUT)
        assert run.returncode == 0, (f"{case}: the host died (exit {run.returncode}: a negative number is "
                                     f"a signal)\n{run.stdout}\n{run.stderr}")
        for cmd, statuses in expected.items():
            got = run.statuses(cmd)
            assert got[:len(statuses)] == statuses, (case, cmd, got, "\n".join(body), run.stderr)
        assert "Fatal" not in run.statuses()
        assert re.search(message, run.stderr), (case, message, run.stderr)
        assert re.search(r"\[Error\] leg logStatusError: ", run.stderr)
        # recovered: the last short run after fmi2Reset is fine and finite
        last = run.values()[-2:]
        assert all(math.isfinite(x) for row in last for x in row)
