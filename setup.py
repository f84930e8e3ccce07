"""The compiled pieces (everything else is in pyproject.toml): bridge/_wire.c, a vehicle-period's
datagrams and trajectory.csv's lines, and controllers/_kernels.c, the per-vehicle step's
arithmetic. Optional: where they cannot be built, the pure-Python paths (bridge/xplane.py,
bridge/mavlink_io.py, bridge/trajectory.py, controllers/cascade.py,
controllers/rotor_watch.py), which give the same bytes and the same bits, are used instead."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            name,
            [source],
            # each product and sum rounded as Python rounds it: no fused multiply-add
            extra_compile_args=["-O2", "-ffp-contract=off"],
            optional=True,
        )
        for name, source in (("bridge._wire", "bridge/_wire.c"), ("controllers._kernels", "controllers/_kernels.c"))
    ]
)
