"""The loader keeps each host thread's Python thread state (fmu_src/loader/lc_loader.c,
keep_thread_state): in a thread the host started without Python, the first FMI call that may
reach Python leaves a thread state behind that lives as long as the thread, whichever entry
point it was (forwarded to pythonfmu, the fast path, fmi2Instantiate, fmi2FreeInstance).
Without it each call's PyGILState_Release deleted the state it had created (a new one, with
a new frame stack, per call).  Checked in the C host (tests/c_host/fmi2_host.c, no Python of
its own: the loader's interpreter), each thread_begin ... thread_end block on a new pthread;
`py_thread_state` asks PyGILState_GetThisThreadState of the thread that runs it.
"""

import compliance_fmus as cs
import pytest


@pytest.fixture(scope="module", params=cs.IDENTS)
def m(request):
    return cs.model(request.param)


def answers(run, cmd="py_thread_state"):
    return [ln[1] for ln in run.lines if ln[0] == cmd]


def test_every_entry_point_keeps_the_threads_state_and_the_run_is_unchanged(m):
    """One nominal run with its calls spread over host threads, each starting with another kind
    of call: the thread has no state before its first call and keeps one after it; the outputs
    are bit-identical to the same run on the main thread."""
    init = cs.init_lines(m, params=m.case.parameters)          # setup, enter, set, exit, get
    assert init[0].startswith("setup ")
    n = 10
    spread = [*cs.header(m), "py_thread_state",
              "thread_begin", "py_thread_state", init[0], "py_thread_state", "thread_end",        # forwarded
              *init[1:],
              "thread_begin", "py_thread_state", *cs.step_lines(m, 0, 0, 5), "py_thread_state",   # fast doStep
              "thread_end",
              "thread_begin", "py_thread_state", *cs.step_lines(m, 0, 5, n), "py_thread_state",   # fast setReal
              "thread_end",
              "thread_begin", "py_thread_state", f"instantiate 1 second {m.guid} 0", "py_thread_state",
              "thread_end",
              "thread_begin", "py_thread_state", "free 1", "py_thread_state", "thread_end",
              "terminate 0", "free 0"]
    run = cs.run_c_host(spread).check()
    assert answers(run) == ["yes"] + ["no", "yes"] * 5, run.stdout     # main: the interpreter's own state
    assert answers(run, "thread_end") == ["ok"] * 5
    assert answers(run, "instantiate") == ["ok", "ok"] and answers(run, "free") == ["ok", "ok"]
    bad = [ln for ln in run.lines if ln[0] not in ("py_thread_state", "thread_end") and ln[1] not in ("OK", "ok")]
    assert not bad, (bad, run.stderr)
    plain = cs.run_c_host([*cs.header(m), *init, *cs.step_lines(m, 0, 0, n), "terminate 0", "free 0"]).check()
    assert run.values() == plain.values() and len(plain.values()) == len(cs.get_lines(m, 0)) * (n + 1)


def test_threads_that_ended_leave_a_few_kilobytes_each():
    """A kept state outlives its thread (nothing tells the interpreter the thread ended): 200
    host threads of one call each cost a few kB each (about 4 kB measured), not more."""
    m = cs.model(cs.MODEL_IDENTIFIER)
    lines = [*cs.header(m), "thread_begin", "setup 0 0", "thread_end", "rss"]
    for _ in range(200):
        lines += ["thread_begin", "setup 0 0", "py_thread_state", "thread_end"]
    lines.append("rss")
    run = cs.run_c_host(lines).check()
    assert answers(run) == ["yes"] * 200
    assert set(answers(run, "setup")) == {"OK"}
    before, after = (int(ln[1]) for ln in run.lines if ln[0] == "rss")
    assert after - before < 200 * 16, f"{(after - before) / 200:.1f} kB per ended thread"


def test_a_host_interpreter_and_its_finalization():
    """A C host with its own interpreter (python_init: its main thread has a state): a thread
    of that host is kept too; after the host finalized its interpreter a new thread's calls
    return statuses without reaching Python, and the host exits normally."""
    m = cs.model(cs.MODEL_IDENTIFIER)
    rt = cs.build_interpreter()
    lines = [f"python_init {rt['libpython']}", *cs.header(m), "py_thread_state",
             "thread_begin", "py_thread_state", "setup 0 0", "py_thread_state", "thread_end",
             "python_finalize",
             "thread_begin", "enter 0", "py_thread_state", "free 0", "thread_end"]
    run = cs.run_c_host(lines, env={"PYTHONPATH": rt["site"]})
    assert run.returncode == 0, (run.returncode, run.stdout[-2000:], run.stderr[-2000:])
    assert answers(run) == ["yes", "no", "yes", "nopython"], run.stdout
    assert answers(run, "setup") == ["OK"] and answers(run, "enter") == ["Error"]
    assert answers(run, "free") == ["ok"]
