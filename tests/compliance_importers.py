"""The importers of the FMI compliance suite's host scripts, other than the C host, run as a script.

``python compliance_importers.py fmpy DIR SCRIPT`` interprets a host script (the small command
language of tests/c_host/fmi2_host.c) with fmpy.fmi2.FMU2Slave, ``... ctypes DIR SCRIPT`` with
ctypes alone (for any python3, also one run with -I: this module imports nothing but the
standard library at its top), each printing fmi2_host's lines; ``... libcosim|ecos|ecos-proxy
FMU EXTRACTED_DIR OUT_JSON`` runs the four-instance co-simulation of compliance_fmus in that
engine and writes its outputs.
"""

import json
import os
import sys
from pathlib import Path


def script_commands(script):
    """The words of each command line of a host script (blank lines and # comments left out)."""
    for raw in Path(script).read_text().splitlines():
        a = raw.split()
        if a and not a[0].startswith("#"):
            yield a


def fmpy_interpret(directory: str, script: str, out=sys.stdout):
    """Interpret a host script with fmpy (the reference importer), printing fmi2_host's lines."""
    from ctypes import byref, c_char, c_char_p, c_double, c_size_t, c_void_p

    from compliance_fmus import Model  # here, not at the top: see the module's docstring
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Integer, fmi2Real, fmi2ValueReference
    names = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
    states, fmus = {}, {}

    def status(fn, *args):
        try:
            r = fn(*args)
            return "OK" if not isinstance(r, int) else names[r]
        except FMICallException as e:
            return names[e.status]

    def say(*words):
        print(*words, file=out, flush=True)

    def log(env, name, st, category, message):
        print(f"[{names[st] if 0 <= st < 6 else st}] {name.decode()} {category.decode()}: {message.decode()}",
              file=sys.stderr, flush=True)

    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        from fmpy.logging import addLoggerProxy  # formats the printf-style message, as fmpy does
        addLoggerProxy(byref(callbacks))
    except Exception:
        pass

    def rss_kb():
        return int(Path("/proc/self/statm").read_text().split()[1]) * (os.sysconf("SC_PAGESIZE") // 1024)

    m = Model(directory)
    for a in script_commands(script):
        cmd = a[0]
        if cmd == "load":
            say("load ok")
            continue
        if cmd == "cycles":  # cycles N WARMUP GUID VR X ...
            n, warm, guid = int(a[1]), int(a[2]), a[3]
            vrs, xs = [int(x) for x in a[4::2]], [float(x) for x in a[5::2]]
            f = FMU2Slave(guid=guid, unzipDirectory=directory, modelIdentifier=m.ident,
                          instanceName="cycle")
            worst, rss_warm = 0, rss_kb()
            for c in range(n):
                if c == warm:
                    rss_warm = rss_kb()
                f.instantiate(callbacks=callbacks)
                for st in (f.fmi2SetupExperiment(f.component, 0, 0.0, 0.0, 0, 0.0),
                           f.fmi2EnterInitializationMode(f.component),
                           f.fmi2SetReal(f.component, (fmi2ValueReference * len(vrs))(*vrs), len(vrs),
                                         (fmi2Real * len(xs))(*xs)),
                           f.fmi2ExitInitializationMode(f.component),
                           *(f.fmi2DoStep(f.component, k * 0.001, 0.001, 1) for k in range(10))):
                    worst = max(worst, st)
                f.fmi2FreeInstance(f.component)
                if (c + 1) % 100 == 0:
                    say("cycle", c + 1, "rss_kb", rss_kb())
            say("cycles", n, "worst", names[worst], "rss_kb_after_warmup", rss_warm, "rss_kb_end", rss_kb())
            continue
        i = int(a[1])
        f = fmus.get(i)
        if cmd == "instantiate":
            f = FMU2Slave(guid=a[3], unzipDirectory=directory, modelIdentifier=m.ident,
                          instanceName=a[2])
            try:
                f.instantiate(callbacks=callbacks, loggingOn=bool(int(a[4])))
                fmus[i] = f
                say("instantiate ok")
            except Exception:
                say("instantiate null")
        elif cmd == "free":
            f.fmi2FreeInstance(f.component)
            say("free ok")
        elif cmd == "setup":
            stop = len(a) > 3
            say(cmd, status(f.fmi2SetupExperiment, f.component, 0, 0.0, float(a[2]), int(stop),
                            float(a[3]) if stop else 0.0))
        elif cmd == "grid":         # as fmi2_host.c's run_grid
            t, h, tstop = float(a[2]), float(a[3]), float(a[4])
            counts, n, last = [0] * 6, 0, 0.0
            while t < tstop:
                hk = tstop - t if t + h > tstop else h
                try:
                    st = f.fmi2DoStep(f.component, t, hk, 1)
                except FMICallException as e:
                    st = e.status
                counts[st] += 1
                n, last = n + 1, hk
                if st > 1:
                    break
                t += hk
            say("grid steps", n, "ok", counts[0], "warning", counts[1], "discard", counts[2], "error",
                sum(counts[3:]), "last_h", repr(last))
        elif cmd == "enter":
            say(cmd, status(f.fmi2EnterInitializationMode, f.component))
        elif cmd == "exit":
            say(cmd, status(f.fmi2ExitInitializationMode, f.component))
        elif cmd == "terminate":
            say(cmd, status(f.fmi2Terminate, f.component))
        elif cmd == "reset":
            say(cmd, status(f.fmi2Reset, f.component))
        elif cmd == "step":
            say(cmd, status(f.fmi2DoStep, f.component, float(a[2]), float(a[3]), 1))
        elif cmd in ("set_real", "set_bool", "set_int"):
            vrs = [int(x) for x in a[2::2]]
            xs = a[3::2]
            n = len(vrs)
            vr_arr = (fmi2ValueReference * n)(*vrs)
            if cmd == "set_real":
                st = status(f.fmi2SetReal, f.component, vr_arr, n, (fmi2Real * n)(*map(float, xs)))
            elif cmd == "set_bool":
                st = status(f.fmi2SetBoolean, f.component, vr_arr, n, (fmi2Boolean * n)(*map(int, xs)))
            else:
                st = status(f.fmi2SetInteger, f.component, vr_arr, n, (fmi2Integer * n)(*map(int, xs)))
            say(cmd, st)
        elif cmd in ("get_real", "get_bool", "get_int"):
            vrs = [int(x) for x in a[2:]]
            n = len(vrs)
            typ, fn = {"get_real": (fmi2Real, f.fmi2GetReal), "get_bool": (fmi2Boolean, f.fmi2GetBoolean),
                       "get_int": (fmi2Integer, f.fmi2GetInteger)}[cmd]
            vals = (typ * n)()
            st = status(fn, f.component, (fmi2ValueReference * n)(*vrs), n, vals)
            text = [repr(float(v)) if cmd == "get_real" else str(int(v)) for v in vals]
            say(cmd, st, *text)
        elif cmd == "get_state":
            s = int(a[2])
            ptr = states.get(s, c_void_p())
            st = status(f.fmi2GetFMUstate, f.component, byref(ptr))
            states[s] = ptr
            say(cmd, st)
        elif cmd == "set_state":
            say(cmd, status(f.fmi2SetFMUstate, f.component, states[int(a[2])]))
        elif cmd == "free_state":
            ptr = states[int(a[2])]
            say(cmd, status(f.fmi2FreeFMUstate, f.component, byref(ptr)))
            states[int(a[2])] = ptr
        elif cmd == "serialize":
            size = c_size_t()
            st = status(f.fmi2SerializedFMUstateSize, f.component, states[int(a[2])], byref(size))
            if st in ("OK", "Warning"):
                buf = (c_char * size.value)()
                st = status(f.fmi2SerializeFMUstate, f.component, states[int(a[2])], buf, size)
                Path(a[3]).write_bytes(bytes(buf))
            say(cmd, st, size.value)
        elif cmd == "deserialize":
            data = Path(a[3]).read_bytes()
            ptr = states.get(int(a[2]), c_void_p())
            buf = (c_char * len(data)).from_buffer_copy(data)
            st = status(f.fmi2DeSerializeFMUstate, f.component, buf, len(data), byref(ptr))
            states[int(a[2])] = ptr
            say(cmd, st)
        elif cmd == "debug_logging":
            cats = (c_char_p * len(a[3:]))(*[x.encode() for x in a[3:]])
            say(cmd, status(f.fmi2SetDebugLogging, f.component, int(a[2]), len(a[3:]), cats))
        elif cmd == "last_successful_time":
            t = c_double()
            st = status(f.fmi2GetRealStatus, f.component, 2, byref(t))
            say(cmd, st, repr(t.value))
        else:
            raise SystemExit(f"unknown command {cmd}")


def ctypes_interpret(directory: str, script: str, out=sys.stdout):
    """A minimal FMI importer with ctypes only (no fmpy), for any python3: runs the commands of
    the nominal scripts and finally reports whether a libpython got mapped into the process."""
    import ctypes
    from ctypes import CFUNCTYPE, POINTER, Structure, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
    names = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
    libc = ctypes.CDLL(None)
    libc.calloc.restype, libc.calloc.argtypes = c_void_p, [c_size_t, c_size_t]
    libc.free.argtypes = [c_void_p]
    LOGGER = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)

    class Callbacks(Structure):
        _fields_ = [("logger", LOGGER), ("allocateMemory", CFUNCTYPE(c_void_p, c_size_t, c_size_t)),
                    ("freeMemory", CFUNCTYPE(None, c_void_p)), ("stepFinished", c_void_p),
                    ("componentEnvironment", c_void_p)]

    def log(env, name, st, category, message):  # the message is used as is (no '%' in them here)
        print(f"[{names[st]}] {name.decode()} {category.decode()}: {message.decode()}", file=sys.stderr, flush=True)

    cb = Callbacks(LOGGER(log), CFUNCTYPE(c_void_p, c_size_t, c_size_t)(lambda n, k: libc.calloc(n, k)),
                   CFUNCTYPE(None, c_void_p)(lambda p: libc.free(p)), None, None)
    lib, inst = None, {}
    resources = Path(directory).resolve().joinpath("resources").as_uri()
    for a in script_commands(script):
        cmd = a[0]
        if cmd == "load":
            lib = ctypes.CDLL(str(Path(directory) / "binaries" / "linux64" / f"{a[1]}.so"))
            for fn in ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                       "fmi2Terminate", "fmi2Reset", "fmi2SetReal", "fmi2SetBoolean", "fmi2GetReal",
                       "fmi2GetBoolean", "fmi2DoStep"):
                getattr(lib, fn).restype = c_int
            lib.fmi2Instantiate.restype = c_void_p
            lib.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p, POINTER(Callbacks), c_int, c_int]
            lib.fmi2SetupExperiment.argtypes = [c_void_p, c_int, c_double, c_double, c_int, c_double]
            lib.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, c_int]
            lib.fmi2FreeInstance.argtypes = [c_void_p]
            for fn in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset"):
                getattr(lib, fn).argtypes = [c_void_p]
            print("load ok", file=out, flush=True)
            continue
        i = int(a[1])
        c = inst.get(i)
        if cmd == "instantiate":
            inst[i] = lib.fmi2Instantiate(a[2].encode(), 1, a[3].encode(), resources.encode(), byref(cb), 0,
                                          int(a[4]))
            print("instantiate", "ok" if inst[i] else "null", file=out, flush=True)
        elif cmd == "free":
            lib.fmi2FreeInstance(c)
            print("free ok", file=out, flush=True)
        elif cmd in ("setup", "enter", "exit", "terminate", "reset", "step"):
            if cmd == "setup":
                st = lib.fmi2SetupExperiment(c, 0, 0.0, float(a[2]), 0, 0.0)
            elif cmd == "step":
                st = lib.fmi2DoStep(c, float(a[2]), float(a[3]), 1)
            else:
                st = getattr(lib, {"enter": "fmi2EnterInitializationMode", "exit": "fmi2ExitInitializationMode",
                                   "terminate": "fmi2Terminate", "reset": "fmi2Reset"}[cmd])(c)
            print(cmd, names[st], file=out, flush=True)
        elif cmd in ("set_real", "set_bool"):
            vrs = [int(x) for x in a[2::2]]
            n = len(vrs)
            if cmd == "set_real":
                st = lib.fmi2SetReal(c_void_p(c), (c_uint * n)(*vrs), c_size_t(n), (c_double * n)(*map(float, a[3::2])))
            else:
                st = lib.fmi2SetBoolean(c_void_p(c), (c_uint * n)(*vrs), c_size_t(n), (c_int * n)(*map(int, a[3::2])))
            print(cmd, names[st], file=out, flush=True)
        elif cmd in ("get_real", "get_bool"):
            vrs = [int(x) for x in a[2:]]
            n = len(vrs)
            vals = (c_double * n)() if cmd == "get_real" else (c_int * n)()
            fn = lib.fmi2GetReal if cmd == "get_real" else lib.fmi2GetBoolean
            st = fn(c_void_p(c), (c_uint * n)(*vrs), c_size_t(n), vals)
            text = [repr(float(v)) if cmd == "get_real" else str(int(v)) for v in vals]
            print(cmd, names[st], *text, file=out, flush=True)
        else:
            raise SystemExit(f"ctypes host: unsupported command {cmd}")
    maps = Path("/proc/self/maps").read_text()
    print("maps", "libpython" if "libpython" in maps else "no-libpython", file=out, flush=True)


def main(argv):
    mode = argv[1]
    if mode == "fmpy":
        fmpy_interpret(argv[2], argv[3])
    elif mode == "ctypes":
        ctypes_interpret(argv[2], argv[3])
    elif mode in ("libcosim", "ecos", "ecos-proxy"):
        # argv: mode FMU EXTRACTED_DIR OUT_JSON
        from compliance_fmus import _cache, ecos_run, libcosim_run
        _cache["fmu"], _cache["dir"] = Path(argv[2]), Path(argv[3])
        if mode == "libcosim":
            rows = libcosim_run(Path(argv[2]))
        elif mode == "ecos":
            rows = ecos_run(argv[2])
        else:
            rows = ecos_run(f"proxyfmu://localhost?file={argv[2]}")
        Path(argv[4]).write_text(json.dumps(rows))
    else:
        raise SystemExit(f"unknown mode {mode}")


if __name__ == "__main__":
    main(sys.argv)
