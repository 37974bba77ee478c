"""The FMU binaries (fmu/native): one shared library per FMI version, built with armrobot.

They are not Python extension modules (they export the FMI functions, not PyInit_*) and
link no libpython; setuptools only compiles them into the package, from which
`armrobot build-fmu` copies them into each FMU. Everything else is in pyproject.toml.
"""

from setuptools import Extension, setup

NATIVE = ["fmu/native/python_api.c", "fmu/native/bridge.c"]


def fmi_binary(version: int) -> Extension:
    return Extension(f"armrobot.fmu._fmi{version}_binary", NATIVE + [f"fmu/native/fmi{version}.c"],
                     depends=["fmu/native/python_api.h", "fmu/native/bridge.h"],
                     extra_compile_args=["-std=c11", "-fvisibility=hidden", "-Wall"],
                     extra_link_args=["-Wl,--no-undefined"],  # the binary must be complete: it links no libpython
                     libraries=["dl", "pthread"])


setup(ext_modules=[fmi_binary(2), fmi_binary(3)])
