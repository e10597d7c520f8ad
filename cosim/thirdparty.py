"""The one place that reaches into third-party internals: fmpy's loaded FMI functions and
libcosimpy's C bindings (libcosimpy._internal), each written against the versions in
WRITTEN_FOR (tests/test_thirdparty.py fails with a clear message on others).

- fmi_function(fmu, name): the ctypes function fmpy loaded for an FMI call (fmpy keeps them
  in the private dict `_functions` of its FMU classes, fmi2 and fmi3 alike).
- libcosim_real_samples(), libcosim_last_error(), libcosim_observer_pointer(observer):
  libcosim's cosim_observer_slave_get_real_samples called directly (libcosimpy's wrapper
  takes step number 0 for "no sample" and drops it), its last error message, and the C
  pointer a CosimObserver holds (a name-mangled private attribute).
"""

import importlib.metadata
from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32
from typing import Any

# package -> the versions whose internals this module was written against
WRITTEN_FOR = {"fmpy": ("0.3.32",), "libcosimpy": ("0.0.6",)}


def version_mismatches() -> dict[str, str]:
    """{package: installed version} for each installed package of WRITTEN_FOR at another
    version (a package not installed is not a mismatch: libcosimpy is optional)."""
    out = {}
    for package, versions in WRITTEN_FOR.items():
        try:
            v = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            continue
        if v not in versions:
            out[package] = v
    return out


def fmi_function(fmu: Any, name: str) -> Any:
    """The ctypes function fmpy loaded for the FMI call `name` (e.g. "fmi2DoStep") of an
    instantiated fmpy FMU2Slave or FMU3Slave."""
    return fmu._functions[name]


def libcosim_real_samples() -> Any:
    """cosim_observer_slave_get_real_samples(observer, slave, ref, from_step, n, values,
    steps, times) -> the number of samples read, as a ctypes function."""
    # libcosimpy: optional (the test extra), only for the libcosim master
    from libcosimpy._internal import libcosimc, wrap_function
    from libcosimpy.CosimObserver import CosimObserver

    return wrap_function(lib=libcosimc(), funcname="cosim_observer_slave_get_real_samples",
                         argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t,
                                   POINTER(c_double), POINTER(c_int64), POINTER(c_int64)],
                         restype=c_int64)


def libcosim_last_error() -> str:
    """libcosim's last error message."""
    # libcosimpy: optional (the test extra), only for the libcosim master
    from libcosimpy._internal import get_last_error_message

    return get_last_error_message()


def libcosim_observer_pointer(observer: Any) -> Any:
    """The C observer a libcosimpy CosimObserver wraps."""
    return observer._CosimObserver__ptr
