"""The one compiled piece: bridge/_wire.c, the sim node's X-Plane datagrams (everything else
is in pyproject.toml). Optional: where it cannot be built, the pure-Python paths in
bridge/xplane.py, which give the same bytes, are used instead."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "bridge._wire",
            ["bridge/_wire.c"],
            # each product and sum rounded as Python rounds it: no fused multiply-add
            extra_compile_args=["-O2", "-ffp-contract=off"],
            optional=True,
        )
    ]
)
