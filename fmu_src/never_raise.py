"""The never-raise discipline of the project's FMU adapters, a part of their shared base
fmu_base.py (bundled beside it: fmu_base.py, "Private names").

pythonfmu 0.7 turns a Python exception into fmi2Fatal and releases its references to the
instance, then again at fmi2FreeInstance, which corrupts the interpreter.  So after
instantiation no FMI entry point raises: an exception is logged as an error and the call
returns its fallback; the loader (fmu_src/loader/lc_loader.c) returns fmi2Error for a call
that logged an error.
"""

import functools


class ModelError(Exception):
    """An expected failure of a model's hook (bad parameters, a step it cannot take): logged as
    an error naming what was wrong; the call does nothing else."""


def raised(self, name, fallback, e, args):
    """What an FMI entry point that raised e returns (see never_raises)."""
    what = str(e) if isinstance(e, ModelError) else f"{type(e).__name__}: {e}"
    try:
        if isinstance(self, type):     # a classmethod (pythonfmu calls it on the class)
            return fallback(self, *args)
        self.error(f"{FMI_NAMES.get(name, name)}: {what}")
        return fallback(self, *args)
    except Exception:  # noqa: BLE001
        return None


def never_raises(fallback):
    """Wrap an FMI entry point so that it never raises into pythonfmu: an exception is logged
    as an error (the loader then returns fmi2Error) and the call returns fallback(self, *args).
    (The per-step entry points set_real, get_real and do_step have the same try/except inline,
    without the wrapper's extra call, and are marked with guarded_inline.)"""
    def wrap(method):
        @functools.wraps(method)
        def guarded(self, *args):
            try:
                return method(self, *args)
            except Exception as e:  # noqa: BLE001  (see the module docstring)
                return raised(self, method.__name__, fallback, e, args)
        guarded.never_raises = True
        return guarded
    return wrap


def guarded_inline(method):
    """Mark an entry point whose body is try: ... except Exception as e: return raised(...)."""
    method.never_raises = True
    return method


FMI_NAMES = {"setup_experiment": "setupExperiment", "enter_initialization_mode": "enterInitializationMode",
              "exit_initialization_mode": "exitInitializationMode", "do_step": "doStep", "terminate": "terminate",
              "get_real": "getReal", "get_integer": "getInteger", "get_boolean": "getBoolean",
              "get_string": "getString", "set_real": "setReal", "set_integer": "setInteger",
              "set_boolean": "setBoolean", "set_string": "setString", "_get_fmu_state": "getFMUstate",
              "_set_fmu_state": "setFMUstate", "_fmu_state_to_bytes": "serializeFMUstate",
              "_fmu_state_from_bytes": "deSerializeFMUstate"}


def NONE(self, *args):              # the fallbacks: what an entry point that raised returns
    return None


def NAN_LIST(self, vrs):
    return [float("nan")] * len(vrs)


def FALSE(self, t, h):
    return False
