"""The step functions named in ``pipelines/odometry.yaml``, one module per step or pair of
steps (``sources``: dataset, depth and vo; ``gps``; ``imu``; ``calibration``; ``fusion``;
``metrics``; ``report``).

Each is a pure function ``(inputs..., cfg, ctx) -> artefact``: ``cfg`` is the step's own
resolved config subtree (the keys declared for it), ``ctx`` only carries progress bars and
logging. They adapt plain config to the library's parameter dataclasses and call the
library; the runner does the caching. Each step's code fingerprint covers its own module
and what it imports, so editing one step's module reruns that step and its dependants.
"""
